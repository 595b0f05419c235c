"""Contract checks of a model-family factory, on data of an environment of the spaces it declares."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from pbrl_bench.api.environment import Environment
from pbrl_bench.api.trajectories import Trajectories
from pbrl_bench.experiment.datasets import episodes_to_trajectories
from pbrl_bench.experiment.families import model_spec
from pbrl_bench.testing.base import (
    Check,
    chain,
    concrete_variant,
    constructor_rule,
    once,
    plugin_name,
    require,
    run_all,
)


def model_checks(factory: Callable[..., Any], env: Environment | None = None) -> Iterator[Check]:
    """The rules of a model-family factory (a :class:`~pbrl_bench.ModelFamily` subclass), on the
    toy chain's data or on ``env``'s (an instance with a concrete dataset variant).

    ``spaces``: ``observation_spaces`` and ``action_spaces`` are non-empty tuples of gymnasium
    space classes that include the environment's. ``fit``: ``fit(data, spec, seed)`` returns a
    :class:`~pbrl_bench.LearnedModel` of the environment's horizon, and two fits with one seed
    agree on ``u_T``. ``u-t``: ``u_T`` of a batch of the data's (obs, action) has one finite,
    non-negative value per row. ``simulate``: rollouts of uniformly random actions are
    ``"simulated"`` trajectories of the horizon (of one decision with ``horizon=1``, a query
    length), starting at start observations of the data.
    ``refit``: ``fit(..., previous=model)`` on the data returns a learned model.
    ``constructor``: ``factory()`` keeps its ``__init__`` parameters as same-named attributes.
    """
    from pbrl_bench.api.model import LearnedModel
    from pbrl_bench.api.policy import UniformRandomPolicy

    name = plugin_name(factory)
    label = f"model family {name!r}"
    target = env if env is not None else chain()

    def data() -> Trajectories:
        episodes = target.generate_episodes(concrete_variant(target), seed=0)
        return episodes_to_trajectories(episodes, target.horizon, target.observation_key)

    offline = once(data)
    fitted = once(lambda: [factory().fit(offline(), model_spec(target), seed=3) for _ in range(2)])

    def spaces() -> None:
        for attr, space in (("observation_spaces", target.observation_space),
                            ("action_spaces", target.action_space)):
            kinds = getattr(factory(), attr, None)
            require(isinstance(kinds, tuple) and kinds and all(isinstance(k, type) for k in kinds),
                     f"{label}: {attr} must be a non-empty tuple of gymnasium space classes, got {kinds!r}")
            assert isinstance(kinds, tuple)
            require(isinstance(space, kinds), f"{label}: {attr} {kinds} excludes the check's {space}")

    def batch() -> tuple[np.ndarray, np.ndarray]:
        trajectories = offline()
        mask = trajectories.mask
        return trajectories.observations[:, :-1][mask][:16], trajectories.actions[mask][:16]

    def fit() -> None:
        spaces()
        first, second = fitted()
        require(isinstance(first, LearnedModel), f"{label}: fit() returned {type(first).__name__}, "
                 "not a pbrl_bench.LearnedModel")
        require(first.horizon == target.horizon, f"{label}: the model's horizon {first.horizon} is not "
                 f"the environment's {target.horizon}")
        obs, actions = batch()
        require(np.array_equal(first.u_T(obs, actions), second.u_T(obs, actions)),
                 f"{label}: two fits with the same seed disagree on u_T")

    def u_t() -> None:
        fit()
        obs, actions = batch()
        u = np.asarray(fitted()[0].u_T(obs, actions))
        require(u.shape == (len(obs),), f"{label}: u_T of {len(obs)} steps has shape {u.shape}")
        require(np.isfinite(u).all() and (u >= 0).all(), f"{label}: u_T must be finite and >= 0")

    def simulate() -> None:
        fit()
        rollouts = fitted()[0].simulate(UniformRandomPolicy(target.action_space), 8, np.random.default_rng(0))
        require(isinstance(rollouts, Trajectories) and len(rollouts) == 8 and rollouts.source == "simulated",
                 f"{label}: simulate(policy, 8, rng) must return 8 'simulated' Trajectories")
        require(rollouts.horizon == target.horizon, f"{label}: simulated horizon {rollouts.horizon} is not "
                 f"{target.horizon}")
        short = fitted()[0].simulate(UniformRandomPolicy(target.action_space), 2, np.random.default_rng(0),
                                     horizon=1)
        require(short.horizon == 1, f"{label}: simulate(policy, 2, rng, horizon=1) has horizon {short.horizon}")
        starts = {np.asarray(o).tobytes() for o in offline().observations[:, 0]}
        require(all(np.asarray(o).tobytes() in starts for o in rollouts.observations[:, 0]),
                 f"{label}: a simulated rollout starts outside the data's start observations")

    def refit() -> None:
        fit()
        again = factory().fit(offline(), model_spec(target), seed=3, previous=fitted()[0])
        require(isinstance(again, LearnedModel), f"{label}: a refit returned {type(again).__name__}")

    yield Check(name, "spaces", spaces)
    yield Check(name, "fit", fit)
    yield Check(name, "u-t", u_t)
    yield Check(name, "simulate", simulate)
    yield Check(name, "refit", refit)
    yield Check(name, "constructor", lambda: constructor_rule("model family", factory))


def check_model(factory: Callable[..., Any], env: Environment | None = None) -> None:
    """Run every :func:`model_checks` rule."""
    run_all(model_checks(factory, env))
