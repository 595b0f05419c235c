"""What a sealed worker answers, as frames (``wire.send_frame``): written in the worker
(``*_message``), read back and checked in the trusted process (:class:`Checker`).

Every reply has a fixed schema: trajectories are three arrays (observations, actions, lengths)
and a source name; pairs two such batches and their reasons; a policy a ``kind`` and its arrays
(``tabular``: ``probs``; ``indexed``: ``actions`` on the learned model's ``state_index``; any
other kind is the learner's own, :meth:`~pbrl_bench.api.learner.PolicyLearner.policy_arrays`).
The checks hold each value to the environment's spaces, the horizon and the counts asked: a
value out of its space, a NaN or a wrong shape fails the trial in one line naming the strategy
and the value.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.api.policy import IndexedPolicy, Policy, TabularPolicy
from pbrl_bench.api.trajectories import SOURCES, PreferencePairs, Trajectories

Arrays = Mapping[str, np.ndarray]
Message = tuple[dict[str, Any], dict[str, np.ndarray]]


class InvalidReply(PbrlBenchError):
    """A sealed worker's reply that its schema, the spaces or the counts asked refuse."""


# -- the worker's side -------------------------------------------------------------------------

def trajectories_message(trajectories: Trajectories, prefix: str) -> Message:
    return ({f"{prefix}.source": trajectories.source},
            {f"{prefix}.observations": trajectories.observations, f"{prefix}.actions": trajectories.actions,
             f"{prefix}.lengths": trajectories.lengths})


def pairs_message(pairs: Any) -> Message:
    if not isinstance(pairs, PreferencePairs):
        return {"pairs": type(pairs).__name__}, {}
    head, arrays = trajectories_message(pairs.first, "first")
    second_head, second = trajectories_message(pairs.second, "second")
    reasons = {f"reason.{name}": np.asarray(value) for name, value in pairs.reasons.items()}
    return {"pairs": "PreferencePairs", **head, **second_head, "reasons": list(pairs.reasons)}, \
        {**arrays, **second, **reasons}


def policy_message(policy: Policy, model: object, learner: Any) -> Message:
    """``policy`` as the learner writes it, else as a ``tabular`` or ``indexed`` policy."""
    own = learner.policy_arrays(policy)
    if own is not None:
        header, arrays = own
        return {"policy": dict(header)}, {f"policy.{k}": v for k, v in arrays.items()}
    if isinstance(policy, TabularPolicy):
        return {"policy": {"kind": "tabular"}}, {"policy.probs": policy.probs}
    index = getattr(model, "state_index", None)
    if isinstance(policy, IndexedPolicy) and index is not None and policy.index == index:
        return {"policy": {"kind": "indexed"}}, {"policy.actions": policy.actions}
    raise PbrlBenchError(f"sealed mode: learner {type(learner).__name__} gave a {type(policy).__name__}, which "
                         "has no array form (PolicyLearner.policy_arrays, docs/architecture.md 'Sealed mode'); "
                         "run with --unsealed")


# -- the trusted process's side ----------------------------------------------------------------

def _first(mask: np.ndarray) -> tuple[int, ...]:
    return tuple(int(i) for i in np.argwhere(mask)[0])


def space_problem(space: gym.Space[Any], values: np.ndarray, what: str, lead: int = 1) -> str | None:
    """What in ``values`` (``(lead axes..., *space.shape)``) lies outside ``space``, naming the
    value and where; None when all lie inside."""
    values = np.asarray(values)
    shape = tuple(space.shape or ())
    if values.ndim != lead + len(shape) or values.shape[lead:] != shape:
        return f"{what} of shape {values.shape}, not {lead} axes then {shape} for {space}"
    if values.size == 0:
        return None
    if values.dtype.kind == "f":
        bad = ~np.isfinite(values)
        if bad.any():
            where = _first(bad)
            return f"{what}{list(where)} = {values[where]} (not a finite number)"
    if isinstance(space, (gym.spaces.Discrete, gym.spaces.MultiDiscrete, gym.spaces.MultiBinary)):
        if values.dtype.kind not in "biuf":
            return f"{what} of dtype {values.dtype} for {space}"
        if values.dtype.kind == "f" and (values != np.round(values)).any():
            where = _first(values != np.round(values))
            return f"{what}{list(where)} = {values[where]} (not an integer) for {space}"
        low: Any
        high: Any
        if isinstance(space, gym.spaces.Discrete):
            low, high = int(space.start), int(space.start) + int(space.n) - 1
        elif isinstance(space, gym.spaces.MultiDiscrete):
            low, high = np.asarray(space.start), np.asarray(space.start) + np.asarray(space.nvec) - 1
        else:
            low, high = 0, 1
        outside = (values < low) | (values > high)
        if outside.any():
            where = _first(outside)
            return f"{what}{list(where)} = {values[where]}, outside {space}"
        return None
    if isinstance(space, gym.spaces.Box):
        if values.dtype.kind not in "biuf":
            return f"{what} of dtype {values.dtype} for {space}"
        outside = (values < space.low) | (values > space.high)
        if outside.any():
            where = _first(outside)
            return f"{what}{list(where)} = {values[where]}, outside {space}"
        return None
    rows = values.reshape(-1, *shape)
    for i, row in enumerate(rows):
        if not space.contains(row):
            return f"{what} row {i} = {row}, outside {space}"
    return None


@dataclass(frozen=True)
class Checker:
    """Reads a worker's replies for strategy ``strategy`` in an environment of these spaces,
    whose trajectories have at most ``horizon`` decisions."""

    strategy: str
    observation_space: gym.Space[Any]
    action_space: gym.Space[Any]
    horizon: int

    def fail(self, what: str) -> InvalidReply:
        return InvalidReply(f"sealed strategy {self.strategy!r} answered {what}")

    def _array(self, arrays: Arrays, name: str, call: str) -> np.ndarray:
        if name not in arrays:
            raise self.fail(f"{call} without {name}")
        return arrays[name]

    def trajectories(self, header: Mapping[str, Any], arrays: Arrays, prefix: str, call: str,
                     n: int | None = None) -> Trajectories:
        """The trajectories ``prefix`` of a reply to ``call``, checked (``n``: their count)."""
        obs, actions, lengths = (self._array(arrays, f"{prefix}.{k}", call)
                                 for k in ("observations", "actions", "lengths"))
        source = header.get(f"{prefix}.source")
        if source not in SOURCES:
            raise self.fail(f"{call} with {prefix}.source {str(source)[:40]!r}, not one of {SOURCES}")
        if lengths.ndim != 1 or lengths.dtype.kind not in "iu":
            raise self.fail(f"{call} with {prefix}.lengths of shape {lengths.shape} and dtype {lengths.dtype}")
        if n is not None and len(lengths) != n:
            raise self.fail(f"{call} with {len(lengths)} trajectories in {prefix}; {n} were asked")
        if obs.ndim < 2 or actions.ndim < 2 or obs.shape[0] != len(lengths) or actions.shape[0] != len(lengths) \
                or obs.shape[1] != actions.shape[1] + 1:
            raise self.fail(f"{call} with {prefix}.observations of shape {obs.shape}, actions {actions.shape} "
                            f"and lengths {lengths.shape}")
        if not 1 <= actions.shape[1] <= self.horizon:
            raise self.fail(f"{call} with {prefix} of {actions.shape[1]} decisions (at most {self.horizon})")
        if len(lengths) and (lengths.min() < 0 or lengths.max() > actions.shape[1]):
            bad = int(lengths[(lengths < 0) | (lengths > actions.shape[1])][0])
            raise self.fail(f"{call} with a length {bad} in {prefix}.lengths (0 to {actions.shape[1]})")
        for what, values, space in ((f"{prefix}.observations", obs, self.observation_space),
                                    (f"{prefix}.actions", actions, self.action_space)):
            problem = space_problem(space, values, what, lead=2)
            if problem:
                raise self.fail(f"{call} with {problem}")
        return Trajectories(obs, actions, lengths, source)

    def pairs(self, header: Mapping[str, Any], arrays: Arrays, n_pairs: int) -> PreferencePairs:
        """A reply to ``select(n_pairs)``: exactly ``n_pairs`` pairs in the spaces, finite reasons."""
        if header.get("pairs") != "PreferencePairs":
            got = str(header.get("pairs"))[:40]
            raise self.fail(f"select with {got}; {n_pairs} PreferencePairs were asked")
        first = self.trajectories(header, arrays, "first", "select", n_pairs)
        second = self.trajectories(header, arrays, "second", "select", n_pairs)
        names = header.get("reasons")
        if not isinstance(names, list) or not all(isinstance(k, str) for k in names):
            raise self.fail("select with reasons that are not a list of names")
        reasons = {}
        for name in names:
            value = self._array(arrays, f"reason.{name}", "select")
            if value.shape != (n_pairs,) or value.dtype.kind not in "biuf" or not np.isfinite(value).all():
                raise self.fail(f"select with reason {name[:40]!r} of shape {value.shape}, dtype {value.dtype}"
                                + ("" if value.dtype.kind not in "f" or np.isfinite(value).all()
                                   else f", value {value[~np.isfinite(value)][0]}")
                                + f" (one finite score per pair, ({n_pairs},))")
            reasons[name] = value
        return PreferencePairs(first, second, reasons)

    def actions(self, arrays: Arrays, n: int) -> np.ndarray:
        """A policy's actions for ``n`` observations."""
        actions = self._array(arrays, "actions", "act")
        if actions.shape[:1] != (n,):
            raise self.fail(f"act with actions of shape {actions.shape} for {n} observations")
        problem = space_problem(self.action_space, actions, "actions")
        if problem:
            raise self.fail(f"act with {problem}")
        return actions

    def returns(self, arrays: Arrays, n: int) -> np.ndarray:
        """A reply to ``returns``: one finite predicted return for each of ``n`` trajectories."""
        values = self._array(arrays, "returns", "returns")
        if values.shape != (n,) or values.dtype.kind != "f" or not np.isfinite(values).all():
            raise self.fail(f"returns of shape {values.shape} and dtype {values.dtype}; ({n},) finite numbers "
                            "were due")
        return values

    def policy(self, header: Mapping[str, Any], arrays: Arrays, model: object, learner: Any) -> Policy:
        """A reply to ``policy``: a ``tabular`` or ``indexed`` policy, or one of the learner's own
        kinds rebuilt by it (``PolicyLearner.policy_from_arrays``) on this process's ``model``."""
        spec = header.get("policy")
        if not isinstance(spec, dict) or not isinstance(spec.get("kind"), str):
            raise self.fail("policy without a policy kind")
        own = {k[len("policy."):]: v for k, v in arrays.items() if k.startswith("policy.")}
        kind = spec["kind"]
        if kind == "tabular":
            return self._tabular(own)
        if kind == "indexed":
            return self._indexed(own, model)
        try:
            return learner.policy_from_arrays(spec, own, model)
        except (ValueError, TypeError, KeyError, RuntimeError) as exc:
            raise self.fail(f"policy with a {kind[:40]!r} policy that learner {type(learner).__name__} refuses: "
                            f"{str(exc).splitlines()[0][:300] if str(exc) else type(exc).__name__}") from None

    def _tabular(self, arrays: Arrays) -> TabularPolicy:
        probs = self._array(arrays, "probs", "policy")
        obs, act = self.observation_space, self.action_space
        if not isinstance(obs, gym.spaces.Discrete) or not isinstance(act, gym.spaces.Discrete):
            raise self.fail(f"policy with a tabular policy for {obs} observations and {act} actions")
        expected = (int(obs.n), int(act.n))
        if probs.ndim != 3 or probs.shape[1:] != expected or probs.shape[0] < self.horizon \
                or probs.dtype.kind != "f":
            raise self.fail(f"policy with probs of shape {probs.shape} and dtype {probs.dtype}; "
                            f"(H >= {self.horizon}, {expected[0]}, {expected[1]}) probabilities were due")
        bad = ~np.isfinite(probs) | (probs < 0) | (probs > 1)
        if bad.any():
            where = _first(bad)
            raise self.fail(f"policy with probs{list(where)} = {probs[where]} (not a probability)")
        sums = probs.sum(axis=-1)
        off = np.abs(sums - 1) > 1e-6
        if off.any():
            where = _first(off)
            raise self.fail(f"policy with probs{list(where)} summing to {sums[where]}, not 1")
        return TabularPolicy(probs)

    def _indexed(self, arrays: Arrays, model: object) -> IndexedPolicy:
        actions = self._array(arrays, "actions", "policy")
        index = getattr(model, "state_index", None)
        if index is None:
            raise self.fail(f"policy with an indexed policy on a {type(model).__name__}, which has no state_index")
        if actions.ndim != 2 or actions.shape[0] < 1 or actions.dtype.kind not in "iu":
            raise self.fail(f"policy with indexed actions of shape {actions.shape} and dtype {actions.dtype}")
        problem = space_problem(self.action_space, actions, "actions", lead=2)
        if problem:
            raise self.fail(f"policy with {problem}")
        return IndexedPolicy(actions, _bounded(index, actions.shape[1], self))


def _bounded(index: Callable[[np.ndarray], np.ndarray], rows: int, checker: Checker
             ) -> Callable[[np.ndarray], np.ndarray]:
    """``index``, failing in one line when it names a row the policy's table does not have."""

    def bounded(obs: np.ndarray) -> np.ndarray:
        found = np.asarray(index(obs))
        if found.size and (found.min() < 0 or found.max() >= rows):
            raise checker.fail(f"policy with an indexed table of {rows} rows; the model indexes row "
                               f"{int(found.max())}")
        return found

    return bounded
