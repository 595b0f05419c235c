"""The learned-model contract: what a transition model promises strategies and learners,
and the model-family plugins that fit one on reward-free data.

A learned model is typed by *capabilities*, each a :class:`typing.Protocol`:

- :class:`LearnedModel` (every model): the horizon, ``u_T``, penalised
  objectives and simulated rollouts;
- :class:`EnumerableModel`: a finite state space with an exact table ``P``
  (planners do exact dynamic programming in it);
- :class:`SteppableModel`: models that are sampled one step at a time (factored
  and continuous observations; RL learners train inside them);
- :class:`FactoredModel`: a steppable model over integer factors that can also
  be tabulated on the factor values seen in the data, for planners;
- :class:`BoxModel`: continuous (Box) observations and actions, sampled one step
  at a time from the data's states (RL learners branch short rollouts from them).

Learners declare the capabilities they accept in ``supported_models``.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Literal, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from pbrl_bench.api.objective import Objective, RewardModel, TrueReward
from pbrl_bench.api.policy import Policy
from pbrl_bench.api.tabular import TabularMDP
from pbrl_bench.api.trajectories import Trajectories

Featurizer = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]
"""(obs (...), actions (...), next obs (...)) -> (..., F) reward features."""


@runtime_checkable
class LearnedModel(Protocol):
    """Every learned transition model ``T_hat``.

    horizon: decisions per episode ``H``.
    u_T(obs, actions): transition uncertainty of each (obs, action), in reward
        units (``r_max`` × the members' disagreement); ``obs`` (N, *obs_shape) and
        ``actions`` (N, *act_shape), or any arrays that broadcast to a batch
        (an enumerable model given ``arange(S)[:, None]`` and ``arange(A)[None]``
        returns its (S, A) table).
    objective(...): ``R + transition_coef·u_T − lambda_R·u_R``, where R is member
        ``member`` of ``rewards`` (their mean when None) or the true reward
        ``base`` (reference rows), in the form the model's learners use.
    simulate(policy, n, rng, horizon): ``n`` rollouts in ``T_hat`` from its start states, of at
        most ``horizon`` decisions (default ``None``: the model's ``horizon``; a query length
        when shorter), source ``"simulated"``.
    """

    horizon: int

    def u_T(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray: ...

    def objective(
        self,
        rewards: RewardModel | None = None,
        member: int | None = None,
        lambda_R: float = 0.0,
        transition_coef: float = 0.0,
        base: TrueReward | None = None,
    ) -> Objective: ...

    def simulate(self, policy: Policy, n: int, rng: np.random.Generator,
                 horizon: int | None = None) -> Trajectories: ...


@runtime_checkable
class EnumerableModel(LearnedModel, Protocol):
    """A model over ``S`` enumerable states: ``P`` (S, A, S) member-mean transitions,
    ``init`` (S,) start distribution, ``terminal`` (S,) bool; objectives carry an
    (S, A) ``table``; ``as_mdp(objective)`` is the learned MDP paying it."""

    n_states: int
    n_actions: int

    @property
    def P(self) -> np.ndarray: ...

    @property
    def init(self) -> np.ndarray: ...

    @property
    def terminal(self) -> np.ndarray: ...

    def as_mdp(self, objective: Objective) -> TabularMDP: ...


@runtime_checkable
class SteppableModel(LearnedModel, Protocol):
    """A model sampled one step at a time; objectives carry a step function ``fn``.

    start_states(n, rng): (n, *obs_shape) draws of the data's start observations.
    step(obs, actions, rng): a draw of (next obs (N, *obs_shape), ended (N,) bool) from ``T_hat``.
    """

    n_actions: int

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray: ...

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]: ...


@runtime_checkable
class FactoredModel(SteppableModel, Protocol):
    """A steppable model over ``F`` integer factors of sizes ``nvec`` (F,), tabulated for planners.

    planning_tables(objective): (next row (S, A), end probability (S, A), t -> reward (S, A))
        on the ``S`` enumerated states (every combination of factor values seen in the data;
        row ``S`` stands for anything outside, absorbing), in the mode of ``T_hat``.
    state_index(obs): (N, F) -> (N,) row of each observation, ``S`` when outside.
    """

    nvec: np.ndarray

    def planning_tables(self, objective: Objective
                        ) -> tuple[np.ndarray, np.ndarray, Callable[[int], np.ndarray]]: ...

    def state_index(self, obs: np.ndarray) -> np.ndarray: ...


@runtime_checkable
class BoxModel(LearnedModel, Protocol):
    """A model of Box observations (D,) and Box actions ``action_space`` (A,), sampled step by step;
    objectives carry a step function ``fn``.

    start_states(n, rng): (n, D) draws of the data's start observations.
    branch_states(n, rng): (n, D) draws of any observation the data acted in (MOPO's branch points).
    data_transitions(n, rng): (obs (n, D), actions (n, A), next obs (n, D)), draws of the data's own
        steps (MOPO's real share of each learner batch); ``n`` None: every step of the data once, in
        order (model-free learners), ``rng`` unused.
    data_episodes(): (N,) int64, the episode (0, 1, ...) of each step of ``data_transitions(None, ·)``,
        in its order (learners that rank the data's episodes, ``filtered-bc``).
    step(obs, actions, rng): a draw of (next obs (N, D), ended (N,) bool) from ``T_hat``.
    """

    action_space: gym.spaces.Box

    def start_states(self, n: int, rng: np.random.Generator) -> np.ndarray: ...

    def branch_states(self, n: int, rng: np.random.Generator) -> np.ndarray: ...

    def data_transitions(self, n: int | None, rng: np.random.Generator
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...

    def data_episodes(self) -> np.ndarray: ...

    def step(self, obs: np.ndarray, actions: np.ndarray, rng: np.random.Generator
             ) -> tuple[np.ndarray, np.ndarray]: ...


CAPABILITIES: tuple[type, ...] = (FactoredModel, EnumerableModel, BoxModel, SteppableModel, LearnedModel)
"""Most specific first: :func:`capability_of` names the first one a model has."""


def capability_of(model: object) -> str:
    """The most specific capability ``model`` has, e.g. ``"EnumerableModel"`` (``"none"`` otherwise)."""
    for capability in CAPABILITIES:
        if isinstance(model, capability):
            return capability.__name__
    return "none"


@dataclass(frozen=True)
class ModelSpec:
    """What a model family is told about an environment (no ground truth).

    observation_space, action_space: the spaces models see; horizon: ``H``;
    r_max: the reward bound that scales ``u_T``; featurize, feature_of: the
    reward features (see :class:`~pbrl_bench.Environment`); options: the
    environment's ``Environment.model_options()`` (family-specific settings).
    """

    observation_space: gym.Space[Any]
    action_space: gym.Space[Any]
    horizon: int
    r_max: float
    featurize: Featurizer
    feature_of: Literal["state-action", "next-state"]
    options: Mapping[str, Any] = field(default_factory=dict)


class ModelFamily(ABC):
    """A model-family plugin (hook ``pbrl_bench_models``): fits learned models on reward-free data.

    observation_spaces, action_spaces: the gymnasium space classes the family
    supports; a trial naming it for other spaces fails before anything runs.
    """

    observation_spaces: ClassVar[tuple[type[gym.Space[Any]], ...]]
    action_spaces: ClassVar[tuple[type[gym.Space[Any]], ...]]

    @abstractmethod
    def fit(
        self,
        data: Trajectories,
        spec: ModelSpec,
        seed: int,
        previous: LearnedModel | None = None,
        cache_dir: Path | None = None,
    ) -> LearnedModel:
        """A model of ``data``'s transitions, deterministic given ``seed``.

        previous: the model this one refits (PbOP's growing data): families may
            continue from it for fewer steps. cache_dir: where a first fit may be
            stored and read back (keyed by the data and the hyper-parameters).
        """

    @classmethod
    def unsupported(cls, observation_space: gym.Space[Any], action_space: gym.Space[Any]) -> str | None:
        """None when the family supports these spaces, else a phrase naming what it supports."""
        for space, allowed, what in ((observation_space, cls.observation_spaces, "observations"),
                                     (action_space, cls.action_spaces, "actions")):
            if not isinstance(space, allowed):
                names = " or ".join(kind.__name__ for kind in allowed)
                return f"supports {names} {what}, not {type(space).__name__}"
        return None
