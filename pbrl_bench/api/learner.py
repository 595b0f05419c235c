"""The policy-learner contract."""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import ClassVar

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.model import LearnedModel, capability_of
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.policy import Policy


class PolicyLearner(ABC):
    """Optimises a policy inside a learned model for a given objective.

    ``supported_models`` lists the model capabilities (protocols of
    :mod:`pbrl_bench.api.model`) the learner accepts, as SB3's
    ``supported_action_spaces``. ``objective`` is the penalised learned reward;
    ``warm_start`` this learner's previous policy for the same role, which
    iterative learners may continue from. Never sees the true environment.

    ``policy_modules``: packages, besides numpy, the harness and the learner's own package,
    whose objects its policies hold (e.g. ``("stable_baselines3", "torch")``); in sealed mode
    the trusted process unpickles a worker's policies from these only.
    """

    supported_models: ClassVar[tuple[type, ...]] = (LearnedModel,)
    policy_modules: ClassVar[tuple[str, ...]] = ()

    @abstractmethod
    def optimize(
        self,
        model: LearnedModel,
        objective: Objective,
        warm_start: Policy | None = None,
        seed: int = 0,
    ) -> Policy:
        """Return a policy maximising ``objective`` in ``model`` over its horizon."""

    @classmethod
    def check_model(cls, model: object, name: str | None = None) -> None:
        """Raise a one-line :class:`PbrlBenchError` unless ``model`` has a supported capability."""
        if any(isinstance(model, capability) for capability in cls.supported_models):
            return
        accepted = ", ".join(capability.__name__ for capability in cls.supported_models)
        raise PbrlBenchError(
            f"learner {name or cls.__name__!r} accepts {accepted}; got {type(model).__name__} "
            f"({capability_of(model)})"
        )
