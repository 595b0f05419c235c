"""The environment contract."""

from __future__ import annotations

import dataclasses
import warnings
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, ClassVar, Literal

import gymnasium as gym
import numpy as np

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.features import FeatureTable
from pbrl_bench.api.model import Featurizer
from pbrl_bench.api.pictures import trajectory_table
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.references import ReferenceValues
from pbrl_bench.api.tabular import TabularMDP

BatchStep = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
"""(obs (n, *obs_shape), actions (n, *act_shape)) -> (next obs, ended (n,) bool): true dynamics
that the observation determines (``Environment.vector_step``)."""

UNDECLARED_TRIAL_MB = 1024
"""What a trial of an environment that declares no ``trial_memory_mb`` counts as, MiB."""


@dataclass(frozen=True)
class EnvironmentDefaults:
    """The trial settings an environment prefers over the harness defaults
    (:mod:`pbrl_bench.experiment.defaults`); a trial or suite may override each.

    It must name its plugins (no core module names a first-party one); a setting left ``None``
    takes the harness default. ``model_options``: what its model family is told beyond the spaces
    (:meth:`Environment.model_options`).
    """

    transition_model: str  # a model family's name
    labeller: str
    learner: str
    batch_size: int | None = None  # queries per round
    lambda_T: float | None = None  # weight of the transition uncertainty u_T
    lambda_R: float | None = None  # weight of the reward uncertainty
    reward_model: str | None = None
    termination: str | None = None  # "end" or "absorb"
    count_skips: bool | None = None
    model_options: Mapping[str, Any] = dataclasses.field(default_factory=dict)

    def given(self) -> dict[str, Any]:
        """``{setting: value}`` of the settings it names (not ``None``; ``model_options`` when not empty)."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        return {name: value for name, value in values.items() if value is not None and value != {}}

    @classmethod
    def of(cls, value: object, owner: str) -> EnvironmentDefaults | None:
        """``value`` (the ``defaults`` of environment class ``owner``) as this type. A mapping is
        converted with a ``DeprecationWarning`` (this release only); a one-line error names an
        unknown or a missing setting and the allowed ones."""
        if value is None or isinstance(value, cls):
            return value
        if not isinstance(value, Mapping):
            raise PbrlBenchError(f"{owner}.defaults must be a pbrl_bench.EnvironmentDefaults, "
                                 f"got {type(value).__name__}")
        fields = dataclasses.fields(cls)
        required = [f.name for f in fields
                    if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
        allowed = f"allowed: {', '.join(f.name for f in fields)} (required: {', '.join(required)})"
        for name in value:
            if name not in {f.name for f in fields}:
                raise PbrlBenchError(f"{owner}.defaults: unknown setting {name!r}; {allowed}")
        for name in required:
            if name not in value:
                raise PbrlBenchError(f"{owner}.defaults: missing setting {name!r}; {allowed}")
        warnings.warn(f"{owner}.defaults is a dict: give a pbrl_bench.EnvironmentDefaults instead; dicts are "
                      "refused from the next release", DeprecationWarning, stacklevel=4)
        return cls(**value)


class Environment(ABC):
    """An environment plugin, in three parts (the class body keeps this order).

    **Seen by models and strategies** (through ``ModelSpec``, the featurizer and the contexts;
    a sealed worker never receives the environment itself): ``horizon``, ``r_max``,
    ``feature_dim``, ``feature_of``, ``observation_key``, ``query_length``, the spaces,
    :meth:`features` / :meth:`featurizer`, :meth:`model_options`, and :meth:`describe` /
    :meth:`render_trajectory` (what a person labelling a query sees).

    **Ground truth** (reaches only the oracle, the evaluator, the dataset builder and online
    strategies' true rollouts): :meth:`make` / :meth:`make_for_models`, :meth:`vector_step`,
    :meth:`generate_episodes` (episodes with the true rewards, stripped on load), :meth:`reward`
    (``time_dependent_reward``), the true ends (:meth:`terminal`, :meth:`feasible`),
    :meth:`tabular_mdp`, :meth:`optimal_policy` and :meth:`reference_returns`. An environment
    without ``tabular_mdp()`` provides ``optimal_policy()`` or ``reference_returns()`` (the
    contract check ``references``).

    **For the harness**: ``name``, ``defaults``, the datasets (``dataset_variants``,
    :meth:`accepts_dataset`, :meth:`dataset_tag`, :meth:`dataset_coordinate`), the readings,
    ``evaluation_episodes`` and ``trial_memory_mb``.

    Every optional member is declared here with its default behaviour; the harness calls them,
    it never looks one up by name.

    ``name`` is the name the environment is registered under; the registry sets
    it on each instance it makes (the hook's mapping is the name's one source).

    Class attributes:
        horizon: decisions per episode ``H``.
        r_max: bound on a step's |reward|; scales the transition uncertainty ``u_T``.
        feature_dim: length ``F`` of :meth:`features`.
        feature_of: ``"state-action"`` (features depend on obs and action) or
            ``"next-state"`` (features depend on the next observation only).
        observation_key: for a ``make()`` env with ``Dict`` observations (all of
            which the datasets record), the key models, policies and rollouts use;
            ``observation_space`` is then that key's space.
        query_length: decisions per queried trajectory; ``None`` (the default): whole episodes.
            When set, offline strategies choose among the offline episodes cut into consecutive
            segments of this length, and simulated and true-environment rollouts for queries
            (``ElicitationContext.simulate``, ``OnlineContext.rollout``) run this many decisions
            from the start states (docs/algorithms.md, "Segment queries").
        time_dependent_reward: ``reward`` takes the decision index ``t`` of each step.
        defaults: the trial settings this environment prefers over the harness defaults, an
            :class:`EnvironmentDefaults` (it names the ``transition_model``, ``labeller`` and
            ``learner``); ``None`` (the default): none, so every trial names its plugins. A plain
            dict is converted once, when the class is defined, with a ``DeprecationWarning``.
        dataset_variants: the names of :meth:`generate_episodes`' datasets; a name ending in
            ``*`` stands for every name of that prefix (:meth:`accepts_dataset`).
        readings: where the source leaves the environment open, the named readings it offers:
            ``{name: (default, other, ...)}``, the default first (chosen by the rule of
            docs/algorithms.md, "Readings"). A trial picks one value of each
            (``TrialConfig.readings``); the harness applies them with :meth:`use_readings` before
            the instance is used, and the environment reads its choice with :meth:`reading`.
        readings_before: for a reading added to an environment that existed without it, the value
            the environment had before (``{name: value}``; default: the reading's default). A
            finished trial whose record does not name the reading ran under it, so an archive keeps
            meaning what it ran when a default changes (``experiment.readings.as_recorded``).
        evaluation_episodes: Monte-Carlo episodes per evaluation (envs without ``tabular_mdp``).
        trial_memory_mb: peak resident memory of one trial's worker process, in MiB
            (``benchmarks/trial_memory.py`` measures it); ``run``'s resource guard counts it once
            per concurrent trial. ``None``: the guard counts
            :data:`UNDECLARED_TRIAL_MB`.
    """

    # ---------------------------------------------------------------- seen by models and strategies

    horizon: int  # decisions per episode; an instance may set it by a reading
    r_max: float  # the largest |reward| of a step; an instance may set it by a reading
    feature_dim: ClassVar[int]
    feature_of: Literal["state-action", "next-state"] = "state-action"  # an instance may set it by a reading
    observation_key: ClassVar[str | None] = None
    query_length: ClassVar[int | None] = None

    @property
    @abstractmethod
    def observation_space(self) -> gym.Space[Any]: ...

    @property
    @abstractmethod
    def action_space(self) -> gym.Space[Any]: ...

    @abstractmethod
    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(..., *obs_shape), (..., *act_shape), (..., *obs_shape) -> (..., F) float32."""

    def featurizer(self) -> Featurizer:
        """:meth:`features` as a sealed worker holds it: a picklable callable of the same
        signature, whose class is defined outside this environment's module and which holds
        no ground truth (docs/architecture.md, "Sealed mode"). Default: a
        :class:`~pbrl_bench.FeatureTable` of :meth:`features` for a Discrete observation space
        (and a Discrete action space unless ``feature_of`` is ``"next-state"``); other
        environments override it to run sealed."""
        obs_space, act_space = self.observation_space, self.action_space
        if isinstance(obs_space, gym.spaces.Discrete):
            states = np.arange(int(obs_space.n))
            if self.feature_of == "next-state":
                return FeatureTable(self.features(states, np.zeros_like(states), states), "next-state")
            if isinstance(act_space, gym.spaces.Discrete):
                s, a = np.meshgrid(states, np.arange(int(act_space.n)), indexing="ij")
                return FeatureTable(self.features(s, a, s), "state-action")
        raise PbrlBenchError(
            f"environment {self.name!r} has no featurizer() for sealed mode ({type(obs_space).__name__} "
            "observations); define one outside its module (docs/architecture.md) or run with --unsealed"
        )

    def model_options(self) -> dict[str, Any]:
        """What its model family is told beyond the spaces (``ModelSpec.options``): a copy of
        ``defaults.model_options``; an environment whose readings choose a model option adds it."""
        return {} if self.defaults is None else dict(self.defaults.model_options)

    def describe(self, obs: Any) -> str:
        """A human-readable rendering of one observation; the oracle logs it beside every
        queried trajectory's observations in ``queries.jsonl``."""
        return str(np.asarray(obs).tolist())

    def render_trajectory(self, observations: np.ndarray, actions: np.ndarray) -> str:
        """A picture of one trajectory for a person to judge, as an HTML fragment (inline SVG
        allowed, no script; escape any text taken from data, as :mod:`pbrl_bench.api.pictures`
        does). observations: (n+1, *obs_shape), actions: (n, *act_shape): the decisions taken.
        The labelling page (``pbrl-bench elicit --labeller human``) shows it for each side of a
        query. Default: a table of the steps, each state as :meth:`describe` renders it."""
        return trajectory_table(observations, actions, self.describe)

    # ---------------------------------------------------------------- ground truth

    time_dependent_reward: ClassVar[bool] = False

    @abstractmethod
    def make(self) -> gym.Env:
        """A fresh true environment (registered with gymnasium, so it has a spec)."""

    def make_for_models(self) -> gym.Env:
        """``make()`` with observations reduced to ``observation_key`` (rollouts, evaluation)."""
        env = self.make()
        if self.observation_key is None:
            return env
        key = self.observation_key
        return gym.wrappers.TransformObservation(env, lambda obs: obs[key], self.observation_space)

    def vector_step(self) -> BatchStep | None:
        """The true dynamics as a function of the observation, for batches: ``step(obs (N,
        *obs_shape), actions (N, *act_shape)) -> (next obs, ended (N,) bool)``, equal to stepping
        ``make_for_models()`` envs one by one (``pbrl_bench.testing`` checks it), where the
        observation determines the next one (deterministic, fully observed). Monte-Carlo
        evaluation then resets gymnasium envs and steps all episodes at once. ``None`` (the
        default): it steps the gymnasium envs one at a time."""
        return None

    @abstractmethod
    def generate_episodes(self, variant: str, seed: int) -> list[Any]:
        """Episodes of the behaviour policy of ``variant`` as Minari ``EpisodeBuffer`` s.

        Deterministic given ``seed``; rewards are the true ones (stripped on load).
        """

    @abstractmethod
    def reward(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray,
               t: np.ndarray | None = None) -> np.ndarray:
        """True reward of each step, shape (...). With ``time_dependent_reward`` it is
        called as ``reward(obs, actions, next_obs, t=t)``, ``t`` (...) the decision index."""

    def _step_shape(self, next_obs: np.ndarray) -> tuple[int, ...]:
        """The batch shape (...) of an array of observations (..., *obs_shape)."""
        ndim = np.ndim(next_obs) - len(self.observation_space.shape or ())
        return tuple(np.shape(next_obs)[:ndim])

    def terminal(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(...) bool: the true dynamics end the episode on this step (ground truth; the oracle
        never scores a trajectory past it). Default: entering a terminal state of the exact MDP,
        and never for an environment without one."""
        mdp = self.tabular_mdp()
        if mdp is None:
            return np.zeros(self._step_shape(next_obs), bool)
        return np.asarray(mdp.terminal_mask[np.asarray(next_obs, dtype=int)])

    def feasible(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(...) bool: the true dynamics can take this step (ground truth; the oracle scores a
        trajectory only up to its first infeasible step). Default: ``P[s, a, s'] > 0`` of the
        exact MDP, and always for an environment without one (override it where a learned model
        can simulate what the true dynamics cannot)."""
        mdp = self.tabular_mdp()
        if mdp is None:
            return np.ones(self._step_shape(next_obs), bool)
        s, a, s_next = (np.asarray(x, dtype=int) for x in (obs, actions, next_obs))
        return np.asarray(mdp.P[s, a, s_next] > 0)

    def tabular_mdp(self) -> TabularMDP | None:
        """The exact MDP with the true reward, or ``None`` when states are not enumerable."""
        return None

    def optimal_policy(self) -> Policy | None:
        """``pi-star`` of an environment without ``tabular_mdp`` (tabular ones get exact DP);
        ``None`` (the default): none, and then :meth:`reference_returns` must give the scale."""
        return None

    def reference_returns(self) -> ReferenceValues | None:
        """Fixed returns of score 0 and 100 (e.g. D4RL's random and expert references), used
        instead of evaluating the uniform and optimal policies; ``None`` (the default): evaluate
        them (exact DP, or ``optimal_policy()`` by Monte Carlo)."""
        return None

    # ---------------------------------------------------------------- for the harness

    name: str = ""
    defaults: ClassVar[EnvironmentDefaults | None] = None
    dataset_variants: ClassVar[tuple[str, ...]] = ("paper",)
    readings: ClassVar[dict[str, tuple[str, ...]]] = {}
    readings_before: ClassVar[dict[str, str]] = {}
    evaluation_episodes: ClassVar[int] = 1000
    trial_memory_mb: ClassVar[int | None] = None

    def __init_subclass__(cls, **kwargs: Any) -> None:
        """A subclass's own ``defaults`` become an :class:`EnvironmentDefaults` (once, here)."""
        super().__init_subclass__(**kwargs)
        if "defaults" in vars(cls):
            cls.defaults = EnvironmentDefaults.of(vars(cls)["defaults"], f"{cls.__module__}.{cls.__qualname__}")

    def accepts_dataset(self, variant: str) -> bool:
        """Whether :meth:`generate_episodes` builds dataset ``variant``. Default: it is one of
        ``dataset_variants`` or has the prefix of one ending in ``*`` (``size-*``: ``size-20``)."""
        return any(variant == name or name.endswith("*") and variant.startswith(name[:-1])
                   for name in self.dataset_variants)

    def dataset_tag(self, variant: str) -> str:
        """The readings that change the episodes of dataset ``variant``, as a short name the
        dataset's id carries (so datasets of two readings are cached apart); default ``""``."""
        return ""

    def dataset_coordinate(self, variant: str) -> tuple[str, float] | None:
        """Where dataset ``variant`` sits on a sweep's x-axis, ``(axis name, x)`` (the report's
        sweep plots, paper Fig. 3); ``None`` (the default): on no sweep."""
        return None

    def use_readings(self, chosen: dict[str, str]) -> None:
        """Take ``chosen`` (a value for some of :attr:`readings`; the others keep their default)
        before anything else is asked of this instance; one-line error on an unknown name or value."""
        for name, value in chosen.items():
            if name not in self.readings:
                raise PbrlBenchError(f"environment {self.name!r} has no reading {name!r}; "
                                     f"its readings: {', '.join(self.readings) or 'none'}")
            if value not in self.readings[name]:
                raise PbrlBenchError(f"reading {name!r} of environment {self.name!r} must be one of "
                                     f"{', '.join(self.readings[name])}, got {value!r}")
        self._chosen = {name: chosen.get(name, values[0]) for name, values in self.readings.items()}
        self._readings_changed()

    def reading(self, name: str) -> str:
        """The value of reading ``name`` this instance uses (its default until :meth:`use_readings`)."""
        chosen: dict[str, str] = getattr(self, "_chosen", {})
        return chosen.get(name, self.readings[name][0])

    def _readings_changed(self) -> None:  # noqa: B027 (a hook; most environments need none)
        """Hook: drop whatever was computed under the previous readings (default: nothing)."""
