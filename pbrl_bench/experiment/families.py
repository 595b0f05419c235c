"""What a trial's model family is told about its environment, and whether the family fits it."""

from __future__ import annotations

from pbrl_bench.api import registry
from pbrl_bench.api.environment import Environment
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.model import Featurizer, ModelFamily, ModelSpec
from pbrl_bench.api.registry import ModelFamilyFactory


def model_spec(env: Environment, featurize: Featurizer | None = None) -> ModelSpec:
    """What model families are told about ``env``: spaces, horizon, reward scale and features
    (``featurize``, by default ``env.features``)."""
    return ModelSpec(env.observation_space, env.action_space, env.horizon, env.r_max,
                     featurize or (lambda o, a, n: env.features(o, a, n)), env.feature_of,
                     env.model_options())


def checked_family(env: Environment, name: str, factory: ModelFamilyFactory) -> ModelFamily:
    """The model family ``factory()`` named ``name``, or a one-line error when it does not
    support ``env``'s spaces (naming the installed families that do)."""
    family: ModelFamily = factory()
    problem = family.unsupported(env.observation_space, env.action_space)
    if problem:
        fitting = [n for n, info in registry.registry()["model"].items()
                   if info.factory.unsupported(env.observation_space, env.action_space) is None]
        raise PbrlBenchError(f"transition_model {name!r} {problem} (environment {env.name!r}); "
                             f"models for it: {', '.join(fitting) or 'none'}")
    return family
