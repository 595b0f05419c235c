"""``filtered-bc``: filtered behaviour cloning (%BC; Chen et al., 2021), model-free, on the data's
best episodes under the objective.

Each ``optimize`` takes every step of the model's data once (``data_transitions(None, ...)``) with
the episode of each (``data_episodes()``), pays the steps ``objective.fn`` (the penalised learned
reward, or the true reward of the references), sums them per episode, keeps the best ``fraction``
of the episodes (at least one; ties broken by a draw from the seed, so a reward that ranks nothing,
the ``zero-reward`` control's, keeps a random ``fraction``), and fits a deterministic actor to
their actions:

    actor:  mean_k (π(s)_k − a_k)²  over minibatches of the kept steps,
    π(s) = center + half · tanh(net((s − mean) / std))   (``td3-bc``'s actor; the data's statistics)

for ``steps`` Adam steps. A warm start continues a copy of the previous policy's actor and Adam
state on this round's kept episodes for ``warm_steps``; the previous policy is left as it was.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pbrl_bench import BoxModel, LearnedModel, Objective, PbrlBenchError, Policy, PolicyLearner
from pbrl_bench_plugins.learners.td3_bc import Actor, actor_arrays, actor_from_arrays, relabel


@dataclass
class Cloner:
    """What a warm start continues: the actor and its Adam optimiser."""

    actor: Actor
    optimiser: torch.optim.Adam
    hidden: tuple[int, ...]


@dataclass(frozen=True)
class FilteredBCPolicy(Policy):
    """The deterministic action of ``actor`` on (N, D) observations; ``cloner`` (None in a pickled
    copy, which a sealed worker sends) is what a warm start continues."""

    actor: Actor
    cloner: Cloner | None = field(default=None, compare=False, repr=False)

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        return self.actor.act(obs)

    def __reduce__(self) -> tuple:
        return (FilteredBCPolicy, (self.actor,))


def best_episodes(returns: np.ndarray, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """Indices of the ``ceil(fraction · E)`` highest of ``returns`` (E,), ties in a random order."""
    keep = max(1, math.ceil(fraction * len(returns)))
    order = np.lexsort((rng.permutation(len(returns)), -returns))
    return np.sort(order[:keep])


class FilteredBC(PolicyLearner):
    """Filtered behaviour cloning (module docstring) on CPU, one torch thread.

    steps: Adam steps of a fresh run; warm_steps: those continuing a ``warm_start``.
    fraction: the share of the data's episodes kept, best first by their return under the
        objective (0.1, the %BC paper's 10 %).
    hidden: hidden ReLU layers of the actor; batch_size, lr: Adam's minibatch and step size.
    """

    supported_models = (BoxModel,)
    policy_modules = ("torch",)
    warm_start_kept = True  # a warm start continues a copy of the previous actor

    def __init__(self, steps: int = 10_000, warm_steps: int = 2_000, fraction: float = 0.1,
                 hidden: tuple[int, ...] = (256, 256), batch_size: int = 256, lr: float = 3e-4):
        if not 0 < fraction <= 1:
            raise ValueError(f"fraction must be a number in (0, 1], got {fraction!r}")
        self.steps, self.warm_steps, self.fraction, self.hidden = steps, warm_steps, fraction, tuple(hidden)
        self.batch_size, self.lr = batch_size, lr

    def policy_arrays(self, policy: Policy) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
        """Sealed mode: a ``FilteredBCPolicy`` as its actor's arrays (``td3_bc.actor_arrays``)."""
        if not isinstance(policy, FilteredBCPolicy):
            return None
        return {"kind": "filtered-bc"}, actor_arrays(policy.actor)

    def policy_from_arrays(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
                           model: LearnedModel) -> Policy:
        """The ``FilteredBCPolicy`` of those arrays (checked by ``actor_from_arrays``), with no cloner."""
        if header.get("kind") != "filtered-bc" or not isinstance(model, BoxModel):
            raise ValueError(f"not a filtered-bc policy of a Box model: {dict(header)}"[:200])
        return FilteredBCPolicy(actor_from_arrays(arrays, self.hidden, model.action_space))

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        torch.set_num_threads(1)
        self.check_model(model, "filtered-bc")
        assert isinstance(model, BoxModel) and objective.fn is not None
        space = model.action_space
        if not isinstance(space, gym.spaces.Box) or not np.isfinite([space.low, space.high]).all():
            raise PbrlBenchError(f"learner 'filtered-bc' acts in bounded Box action spaces; got {space}")
        rng = np.random.default_rng(seed)
        obs, actions, nxt = model.data_transitions(None, rng)
        _, episodes = np.unique(np.asarray(model.data_episodes(), np.int64), return_inverse=True)
        returns = np.bincount(episodes, weights=relabel(objective, obs, actions, nxt))  # (E,), E episodes
        rows = np.flatnonzero(np.isin(episodes, best_episodes(returns, self.fraction, rng)))
        if len(rows) < self.batch_size:
            raise PbrlBenchError(f"learner 'filtered-bc': the kept episodes have {len(rows)} steps, fewer "
                                 f"than batch_size {self.batch_size}")
        cloner = self._continued(warm_start, obs.shape[1], space)
        if cloner is None:
            cloner, steps = self._fresh(obs, space, torch.Generator().manual_seed(seed)), self.steps
        else:
            steps = self.warm_steps
        states = cloner.actor.normalise(obs[rows])
        targets = torch.as_tensor(np.asarray(actions[rows], np.float32))
        self._train(cloner, states, targets, steps, torch.Generator().manual_seed(seed + 1))
        return FilteredBCPolicy(cloner.actor, cloner)

    def _continued(self, warm_start: Policy | None, obs_dim: int, space: gym.spaces.Box) -> Cloner | None:
        """A copy of ``warm_start``'s cloner when it is a filtered-bc policy of these shapes, else None."""
        if not isinstance(warm_start, FilteredBCPolicy) or warm_start.cloner is None:
            return None
        if warm_start.cloner.hidden != self.hidden or not warm_start.actor.fits(obs_dim, space):
            return None
        return copy.deepcopy(warm_start.cloner)

    def _fresh(self, obs: np.ndarray, space: gym.spaces.Box, generator: torch.Generator) -> Cloner:
        """A new actor (fan-in uniform init from ``generator``) with the data's normaliser."""
        actor = Actor.fresh(obs, space, self.hidden, generator)
        return Cloner(actor, torch.optim.Adam(actor.net.parameters(), lr=self.lr), self.hidden)

    def _train(self, cloner: Cloner, states: torch.Tensor, targets: torch.Tensor, steps: int,
               generator: torch.Generator) -> None:
        """``steps`` Adam steps of the mean squared action error on minibatches drawn with
        replacement from (standardised states (N, D), actions (N, A))."""
        actor = cloner.actor
        for _ in range(steps):
            rows = torch.randint(len(states), (self.batch_size,), generator=generator)
            loss = (actor.squash(actor.net, states[rows]) - targets[rows]).square().mean()
            cloner.optimiser.zero_grad(set_to_none=True)
            loss.backward()
            cloner.optimiser.step()
