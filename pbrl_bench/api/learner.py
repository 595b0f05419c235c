"""The policy-learner contract."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.model import LearnedModel, capability_of
from pbrl_bench.api.objective import Objective
from pbrl_bench.api.policy import Policy


class PolicyLearner(ABC):
    """Optimises a policy inside a learned model for a given objective.

    ``supported_models`` lists the model capabilities (protocols of
    :mod:`pbrl_bench.api.model`) the learner accepts, as SB3's
    ``supported_action_spaces``. ``objective`` is the penalised learned reward;
    ``warm_start`` this learner's previous policy for the same role (or, for a candidate's
    first run with ``candidate_policies(..., start="final")``, the final policy), which iterative learners may
    continue from. Never sees the true environment.

    ``policy_modules``: packages, besides numpy, the harness and the learner's own package,
    whose objects its policies hold (e.g. ``("stable_baselines3", "torch")``); informative only
    (sealed mode no longer unpickles policies).

    Sealed mode sends the policies a checkpoint evaluates from the worker to the trusted process
    as arrays: ``TabularPolicy`` (its ``probs``) and ``IndexedPolicy`` on the model's
    ``state_index`` cross as they are; a learner whose policies are of another class writes them
    with ``policy_arrays`` and rebuilds them with ``policy_from_arrays``.
    """

    supported_models: ClassVar[tuple[type, ...]] = (LearnedModel,)
    policy_modules: ClassVar[tuple[str, ...]] = ()
    warm_start_kept: ClassVar[bool] = False
    """True when ``optimize`` leaves its ``warm_start`` as it was (it continues a copy, or ignores
    it), so one policy may start several roles: ``candidate_policies(..., start="final")`` needs it.
    False (the default) for a learner that trains its warm start in place (``sb3-sac``, ``sb3-ppo``)."""

    @abstractmethod
    def optimize(
        self,
        model: LearnedModel,
        objective: Objective,
        warm_start: Policy | None = None,
        seed: int = 0,
    ) -> Policy:
        """Return a policy maximising ``objective`` in ``model`` over its horizon."""

    def policy_arrays(self, policy: Policy) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
        """Sealed mode, in the worker: ``policy`` as a JSON-able header (with a ``kind`` of the
        learner's own) and named numeric arrays; None (the default) for a ``TabularPolicy`` or an
        ``IndexedPolicy``, which cross without it."""
        return None

    def policy_from_arrays(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
                           model: LearnedModel) -> Policy:
        """Sealed mode, in the trusted process: the policy ``policy_arrays`` wrote, rebuilt on this
        process's copy of ``model``. The arrays come from untrusted code: check them (names,
        shapes, finite values) and raise ``ValueError`` with one line for any you refuse."""
        raise ValueError(f"{type(self).__name__} writes no {header.get('kind')!r} policies")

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
