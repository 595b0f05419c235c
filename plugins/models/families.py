"""The first-party model families: how many steps a fit takes, and how a refit continues."""

from __future__ import annotations

from pathlib import Path
from typing import ClassVar

import gymnasium as gym

from pbrl_bench import U_T_UNSEEN, LearnedModel, ModelFamily, ModelSpec, PbrlBenchError, Trajectories
from pbrl_bench_plugins.models.factored import FactoredTransitionEnsemble
from pbrl_bench_plugins.models.factored_model import FactoredEnsembleModel
from pbrl_bench_plugins.models.gaussian import PAPER_HIDDEN, GaussianTransitionEnsemble
from pbrl_bench_plugins.models.gaussian_model import GaussianEnsembleModel
from pbrl_bench_plugins.models.tabular import TabularTransitionEnsemble, TransitionKind
from pbrl_bench_plugins.models.tabular_model import EnsembleMeanModel


class _Tabular(ModelFamily):
    """A :class:`TabularTransitionEnsemble` of ``kind``: ``steps`` full-batch Adam steps from
    scratch (cached), ``refit_steps`` when continuing from the previous model (PbOP).
    ``spec.options["unseen"]``: ``u_T`` at untried actions (``U_T_UNSEEN``, default ``max``;
    the environment's reading ``u_T_unseen``)."""

    observation_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)
    action_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)
    kind: ClassVar[TransitionKind]

    def __init__(self, steps: int = 500, refit_steps: int = 200):
        self.steps, self.refit_steps = steps, refit_steps

    def fit(self, data: Trajectories, spec: ModelSpec, seed: int, previous: LearnedModel | None = None,
            cache_dir: Path | None = None) -> EnsembleMeanModel:
        unseen = spec.options.get("unseen", U_T_UNSEEN[0])
        if unseen not in U_T_UNSEEN:
            raise PbrlBenchError(f"model option unseen must be one of {', '.join(U_T_UNSEEN)}, got {unseen!r}")
        n_states = int(spec.observation_space.n)  # type: ignore[attr-defined]
        n_actions = int(spec.action_space.n)  # type: ignore[attr-defined]
        steps = self.steps if previous is None else self.refit_steps
        ensemble = TabularTransitionEnsemble(n_states, n_actions, kind=self.kind, steps=steps, seed=seed)
        if isinstance(previous, EnsembleMeanModel):
            ensemble.fit(data, warm_start=previous.ensemble)
        else:
            ensemble.fit(data, cache_dir=cache_dir)
        return EnsembleMeanModel(ensemble, spec.horizon, spec.r_max, spec.featurize, spec.feature_of, unseen)


class Counts(_Tabular):
    """Maximum likelihood counts plus one Dirichlet(1) pseudo-count drawn per member."""

    kind = "counts"


class Linear(_Tabular):
    """A softmax classifier on the joint one-hot of (s, a), N(0, 1) initial logits."""

    kind = "linear"


class MLP(_Tabular):
    """one-hot(s) ⊕ one-hot(a) -> 32 -> 32 -> S logits."""

    kind = "mlp"


class Factored(ModelFamily):
    """A :class:`FactoredTransitionEnsemble`: ``steps`` minibatch Adam steps from scratch (cached),
    ``refit_steps`` when continuing from the previous model. ``spec.options["joint"]``: groups of
    factors whose joint value is also an input (e.g. ``((0, 1),)``, the agent's cell);
    ``spec.options["relative"]``: pairs of factors whose difference the end network sees
    (e.g. ``((0, 3), (1, 4))``, the agent's offset from the goal)."""

    observation_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.MultiDiscrete,)
    action_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Discrete,)

    def __init__(self, steps: int = 3000, refit_steps: int = 500):
        self.steps, self.refit_steps = steps, refit_steps

    def fit(self, data: Trajectories, spec: ModelSpec, seed: int, previous: LearnedModel | None = None,
            cache_dir: Path | None = None) -> FactoredEnsembleModel:
        steps = self.steps if previous is None else self.refit_steps
        ensemble = FactoredTransitionEnsemble(
            spec.observation_space.nvec, int(spec.action_space.n),  # type: ignore[attr-defined]
            joint=spec.options.get("joint", ()), relative=spec.options.get("relative", ()), steps=steps,
            seed=seed,
        )
        if isinstance(previous, FactoredEnsembleModel):
            ensemble.fit(data, warm_start=previous.ensemble)
        else:
            ensemble.fit(data, cache_dir=cache_dir)
        return FactoredEnsembleModel(ensemble, data, spec.horizon, spec.r_max, spec.featurize, spec.feature_of)


class Gaussian(ModelFamily):
    """A :class:`GaussianTransitionEnsemble` (hidden layers ``hidden``, the paper's by default):
    ``steps`` minibatch Adam steps of ``batch_size`` from scratch (cached), ``refit_steps`` when
    continuing from the previous model (PbOP)."""

    observation_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Box,)
    action_spaces: ClassVar[tuple[type[gym.Space], ...]] = (gym.spaces.Box,)

    def __init__(self, steps: int = 4000, refit_steps: int = 300, batch_size: int = 256,
                 hidden: tuple[int, ...] = PAPER_HIDDEN):
        self.steps, self.refit_steps, self.batch_size, self.hidden = steps, refit_steps, batch_size, hidden

    def fit(self, data: Trajectories, spec: ModelSpec, seed: int, previous: LearnedModel | None = None,
            cache_dir: Path | None = None) -> GaussianEnsembleModel:
        steps = self.steps if previous is None else self.refit_steps
        ensemble = GaussianTransitionEnsemble(hidden=self.hidden, steps=steps, batch_size=self.batch_size,
                                              seed=seed)
        if isinstance(previous, GaussianEnsembleModel):
            ensemble.fit(data, warm_start=previous.ensemble)
        else:
            ensemble.fit(data, cache_dir=cache_dir)
        return GaussianEnsembleModel(ensemble, data, spec.horizon, spec.r_max, spec.featurize,
                                     spec.action_space)  # type: ignore[arg-type]
