"""Batches of reward-free trajectories and preference pairs."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

SOURCES = ("offline", "simulated", "rollout")


@dataclass(frozen=True)
class Trajectories:
    """A padded batch of ``N`` trajectories with at most ``H`` decisions.

    observations: (N, H+1, *obs_shape); entries past ``lengths[i]`` repeat the last one.
    actions: (N, H, *act_shape); entries at ``t >= lengths[i]`` are padding.
    lengths: (N,) number of decisions actually taken.
    source: provenance of the whole batch, one of ``SOURCES``.

    There is deliberately no reward field: nothing downstream of the dataset
    loader can read a reward from a trajectory.
    """

    observations: np.ndarray
    actions: np.ndarray
    lengths: np.ndarray
    source: str

    def __post_init__(self) -> None:
        if self.source not in SOURCES:
            raise ValueError(f"source must be one of {SOURCES}, got {self.source!r}")
        n = len(self.lengths)
        if self.observations.shape[0] != n or self.actions.shape[0] != n:
            raise ValueError("observations, actions and lengths disagree on the batch size")
        if self.observations.shape[1] != self.actions.shape[1] + 1:
            raise ValueError("observations must have one more step than actions")

    def __len__(self) -> int:
        return len(self.lengths)

    @property
    def horizon(self) -> int:
        return int(self.actions.shape[1])

    @property
    def mask(self) -> np.ndarray:
        """(N, H) bool: True where a decision was taken."""
        return np.arange(self.horizon)[None, :] < self.lengths[:, None]

    def take(self, index: np.ndarray) -> Trajectories:
        """The sub-batch ``index`` (any integer index array)."""
        index = np.asarray(index)
        return Trajectories(
            self.observations[index], self.actions[index], self.lengths[index], self.source
        )

    def cut(self, lengths: np.ndarray) -> Trajectories:
        """Each trajectory cut to ``lengths`` (N,) decisions (at most its own), padded again by
        repeating its last observation and action."""
        lengths = np.minimum(np.asarray(lengths, dtype=self.lengths.dtype), self.lengths)
        obs, actions = self.observations.copy(), self.actions.copy()
        for i in np.flatnonzero(lengths < self.lengths):
            n = int(lengths[i])
            obs[i, n + 1 :] = obs[i, n]
            if n:
                actions[i, n:] = actions[i, n - 1]
        return Trajectories(obs, actions, lengths, self.source)

    def absorbed(self, where: np.ndarray | None = None) -> Trajectories:
        """The trajectories ``where`` (N,) bool (default all) that ended before the horizon
        continued in their last state to it: their padding (the repeated last observation and
        action) becomes decisions, so every such trajectory has ``H`` decisions. This is the
        absorbing-state view of termination (``termination: absorb``)."""
        grow = self.lengths < self.horizon
        if where is not None:
            grow &= np.asarray(where, bool)
        actions = self.actions.copy()
        for i in np.flatnonzero(grow & (self.lengths > 0)):
            actions[i, self.lengths[i] :] = actions[i, self.lengths[i] - 1]
        return Trajectories(self.observations, actions, np.where(grow, self.horizon, self.lengths), self.source)

    def segments(self, length: int) -> Trajectories:
        """Each trajectory cut into consecutive segments of ``length`` decisions, in order
        (decisions ``0..length−1``, ``length..2·length−1``, ...; a trajectory's last segment may be
        shorter): a batch of horizon ``length``, ``Σ_i ⌈lengths[i] / length⌉`` segments."""
        if length < 1:
            raise ValueError(f"a segment needs at least one decision, got length {length}")
        k = -(-self.horizon // length)
        pad = k * length - self.horizon  # padding past the horizon repeats the last entries
        obs = np.concatenate([self.observations, np.repeat(self.observations[:, -1:], pad, axis=1)], axis=1)
        actions = np.concatenate([self.actions, np.repeat(self.actions[:, -1:], pad, axis=1)], axis=1)
        starts = np.arange(k) * length
        window = starts[:, None] + np.arange(length + 1)  # (k, length+1)
        lengths = np.clip(self.lengths[:, None] - starts[None, :], 0, length).reshape(-1)
        keep = lengths > 0
        return Trajectories(
            obs[:, window].reshape(-1, length + 1, *obs.shape[2:])[keep],
            actions[:, window[:, :-1]].reshape(-1, length, *actions.shape[2:])[keep],
            lengths[keep].astype(self.lengths.dtype), self.source,
        )

    @staticmethod
    def concatenate(batches: list[Trajectories], source: str | None = None) -> Trajectories:
        """Stack batches of equal horizon; ``source`` defaults to the first batch's."""
        return Trajectories(
            np.concatenate([b.observations for b in batches]),
            np.concatenate([b.actions for b in batches]),
            np.concatenate([b.lengths for b in batches]),
            source or batches[0].source,
        )


@dataclass(frozen=True)
class PreferencePairs:
    """``N`` queries: ``first[i]`` against ``second[i]``.

    reasons: why a strategy asked each pair, ``{name: (N,) score}`` (e.g. ``{"u_P": ...}``, the
        preference uncertainty the strategy maximised); optional. The oracle logs them with each
        query and a person's labelling page shows them; nothing is fit on them.
    """

    first: Trajectories
    second: Trajectories
    reasons: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if len(self.first) != len(self.second):
            raise ValueError("a preference batch needs as many first as second trajectories")
        for name, scores in self.reasons.items():
            if np.shape(scores) != (len(self.first),):
                raise ValueError(f"reason {name!r} needs one score per pair, ({len(self.first)},); "
                                 f"got shape {np.shape(scores)}")

    def __len__(self) -> int:
        return len(self.first)

    @staticmethod
    def concatenate(batches: list[PreferencePairs]) -> PreferencePairs:
        """Stack batches of pairs in order; a reason is kept when every batch gives it."""
        names = sorted(set.intersection(*(set(b.reasons) for b in batches)))
        return PreferencePairs(Trajectories.concatenate([b.first for b in batches]),
                               Trajectories.concatenate([b.second for b in batches]),
                               {name: np.concatenate([np.asarray(b.reasons[name]) for b in batches])
                                for name in names})

    def take(self, index: np.ndarray) -> PreferencePairs:
        """The sub-batch ``index`` (any integer index array), with its reasons."""
        return PreferencePairs(self.first.take(index), self.second.take(index),
                               {name: np.asarray(scores)[index] for name, scores in self.reasons.items()})
