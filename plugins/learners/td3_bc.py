"""``td3-bc``: TD3+BC (Fujimoto & Gu, 2021), model-free, on the data's own steps paid by the objective.

Each ``optimize`` takes every step of the model's data once (``data_transitions(None, ...)``),
pays it ``objective.fn`` (the penalised learned reward, or the true reward of the references;
decision index 0, as the HalfCheetah rewards do not depend on it), standardises the observations
by the data's mean and std, and runs ``steps`` minibatch gradient steps of TD3 whose actor also
imitates the data's actions:

    critics:  Σ_i (Q_i(s, a) − y)²,   y = r + γ · min_j Q'_j(s', clip(π'(s') + clip(σε, −c, c)))
    actor:    −λ · Q_1(s, π(s)) + mean_k (π(s)_k − a_k)²,   λ = α / mean_batch |Q_1(s, π(s))|

(λ is not differentiated; the actor and the target networks are updated every ``policy_delay``
critic steps, the targets by Polyak averaging with ``tau``). The data's steps never end
(HalfCheetah never terminates, and a ``BoxModel``'s data carry no end flag), so every target
bootstraps. A warm start continues a copy of the previous policy's networks, targets, Adam
states and normaliser for ``warm_steps``; the previous policy is left as it was.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np
import torch

from pbrl_bench import BoxModel, EnsembleMLP, LearnedModel, Objective, PbrlBenchError, Policy, PolicyLearner

RELABEL_CHUNK = 65_536
"""Data steps paid by one call of ``objective.fn`` (bounds the memory of the relabelling)."""


@dataclass
class Actor:
    """``π(obs) = center + half · tanh(net((obs − mean) / std))``: ``net`` an :class:`EnsembleMLP` of
    one member; ``mean``, ``std`` (D,) the data's observation statistics; ``center``, ``half`` (A,)
    the action box's middle and half-width."""

    net: EnsembleMLP
    mean: torch.Tensor
    std: torch.Tensor
    center: torch.Tensor
    half: torch.Tensor

    def normalise(self, obs: np.ndarray | torch.Tensor) -> torch.Tensor:
        """(N, D) observations -> (N, D) float32 standardised ones."""
        return (torch.as_tensor(np.asarray(obs, np.float32)) - self.mean) / self.std

    def squash(self, net: EnsembleMLP, x: torch.Tensor) -> torch.Tensor:
        """(N, D) standardised observations -> (N, A) actions of ``net`` (the actor or its target)."""
        return self.center + self.half * torch.tanh(net(x)[0])

    @classmethod
    def fresh(cls, obs: np.ndarray, space: gym.spaces.Box, hidden: tuple[int, ...],
              generator: torch.Generator) -> Actor:
        """A new actor of ``hidden`` layers (fan-in uniform init from ``generator``) for ``space``,
        standardising by the mean and std (+ 10⁻³, the paper's ε) of ``obs`` (N, D)."""
        low, high = (torch.as_tensor(np.asarray(b, np.float32)) for b in (space.low, space.high))
        mean = torch.as_tensor(obs.mean(axis=0), dtype=torch.float32)
        std = torch.as_tensor(obs.std(axis=0), dtype=torch.float32) + 1e-3
        return cls(EnsembleMLP(1, obs.shape[1], space.shape[0], hidden, generator), mean, std,
                   (high + low) / 2, (high - low) / 2)

    def fits(self, obs_dim: int, space: gym.spaces.Box) -> bool:
        """Whether this actor reads ``obs_dim`` observations and acts in ``space``'s shape."""
        return self.mean.shape == (obs_dim,) and self.center.shape == space.shape

    def act(self, obs: np.ndarray) -> np.ndarray:
        """(N, D) raw observations -> (N, A) float32 actions, no gradient."""
        with torch.no_grad():
            actions = self.squash(self.net, self.normalise(obs))
        return actions.numpy().astype(np.float32)


@dataclass
class Trainer:
    """What a warm start continues: the actor, its target, the twin critics (an
    :class:`EnsembleMLP` of two members on ``obs ⊕ action``) and their target, both Adam optimisers,
    and ``updates``, the critic steps taken so far (the policy delay counts on it)."""

    actor: Actor
    actor_target: EnsembleMLP
    critic: EnsembleMLP
    critic_target: EnsembleMLP
    actor_optimiser: torch.optim.Adam
    critic_optimiser: torch.optim.Adam
    hidden: tuple[int, ...]
    updates: int = 0


@dataclass(frozen=True)
class TD3BCPolicy(Policy):
    """The deterministic action of ``actor`` on (N, D) observations; ``trainer`` (None in a pickled
    copy, which a sealed worker sends: it needs the actor alone) is what a warm start continues."""

    actor: Actor
    trainer: Trainer | None = field(default=None, compare=False, repr=False)

    def act(self, obs: np.ndarray, t: int, rng: np.random.Generator) -> np.ndarray:
        return self.actor.act(obs)

    def __reduce__(self) -> tuple:
        return (TD3BCPolicy, (self.actor,))


class TD3BC(PolicyLearner):
    """TD3+BC (module docstring) on CPU, one torch thread, in any Box learned model's data.

    steps: gradient (critic) steps of a fresh run; warm_steps: those continuing a ``warm_start``.
    alpha: the behaviour-regularisation weight α (the paper's 2.5 by default; the HalfCheetah
        suite sets one per dataset, docs/algorithms.md).
    hidden: hidden ReLU layers of the actor and of each critic (the paper's 256, 256).
    batch_size, lr, gamma, tau, policy_noise, noise_clip, policy_delay: TD3's (the paper's values;
        the noise and its clip in units of the action box's half-width).
    """

    supported_models = (BoxModel,)
    policy_modules = ("torch",)
    warm_start_kept = True  # a warm start continues a copy of the previous trainer

    def __init__(self, steps: int = 30_000, warm_steps: int = 5_000, alpha: float = 2.5,
                 hidden: tuple[int, ...] = (256, 256), batch_size: int = 256, lr: float = 3e-4,
                 gamma: float = 0.99, tau: float = 0.005, policy_noise: float = 0.2, noise_clip: float = 0.5,
                 policy_delay: int = 2):
        if not alpha >= 0:
            raise ValueError(f"alpha must be a number >= 0, got {alpha!r}")
        self.steps, self.warm_steps, self.alpha, self.hidden = steps, warm_steps, alpha, tuple(hidden)
        self.batch_size, self.lr, self.gamma, self.tau = batch_size, lr, gamma, tau
        self.policy_noise, self.noise_clip, self.policy_delay = policy_noise, noise_clip, policy_delay

    def policy_arrays(self, policy: Policy) -> tuple[dict[str, Any], dict[str, np.ndarray]] | None:
        """Sealed mode: a ``TD3BCPolicy`` as its actor's arrays (``actor_arrays``)."""
        return ({"kind": "td3-bc"}, actor_arrays(policy.actor)) if isinstance(policy, TD3BCPolicy) else None

    def policy_from_arrays(self, header: Mapping[str, Any], arrays: Mapping[str, np.ndarray],
                           model: LearnedModel) -> Policy:
        """The ``TD3BCPolicy`` of those arrays (checked by ``actor_from_arrays``), with no trainer."""
        if header.get("kind") != "td3-bc" or not isinstance(model, BoxModel):
            raise ValueError(f"not a td3-bc policy of a Box model: {dict(header)}"[:200])
        return TD3BCPolicy(actor_from_arrays(arrays, self.hidden, model.action_space))

    def optimize(self, model: LearnedModel, objective: Objective, warm_start: Policy | None = None,
                 seed: int = 0) -> Policy:
        torch.set_num_threads(1)
        self.check_model(model, "td3-bc")
        assert isinstance(model, BoxModel) and objective.fn is not None
        space = model.action_space
        if not isinstance(space, gym.spaces.Box) or not np.isfinite([space.low, space.high]).all():
            raise PbrlBenchError(f"learner 'td3-bc' acts in bounded Box action spaces; got {space}")
        obs, actions, nxt = model.data_transitions(None, np.random.default_rng(seed))
        if len(obs) < self.batch_size:
            raise PbrlBenchError(f"learner 'td3-bc': the model's data has {len(obs)} steps, fewer than "
                                 f"batch_size {self.batch_size}")
        reward = relabel(objective, obs, actions, nxt)
        generator = torch.Generator().manual_seed(seed)
        trainer = self._continued(warm_start, obs.shape[1], space)
        if trainer is None:
            trainer, steps = self._fresh(obs, space, generator), self.steps
        else:
            steps = self.warm_steps
        norm = trainer.actor.normalise
        batch = (norm(obs), torch.as_tensor(np.asarray(actions, np.float32)), torch.as_tensor(reward[:, None]),
                 norm(nxt))
        self._train(trainer, batch, steps, generator, space)
        return TD3BCPolicy(trainer.actor, trainer)

    def _continued(self, warm_start: Policy | None, obs_dim: int, space: gym.spaces.Box) -> Trainer | None:
        """A copy of ``warm_start``'s trainer when it is a td3-bc policy of these shapes, else None."""
        if not isinstance(warm_start, TD3BCPolicy) or warm_start.trainer is None:
            return None
        if warm_start.trainer.hidden != self.hidden or not warm_start.actor.fits(obs_dim, space):
            return None
        return copy.deepcopy(warm_start.trainer)

    def _fresh(self, obs: np.ndarray, space: gym.spaces.Box, generator: torch.Generator) -> Trainer:
        """New networks (fan-in uniform init from ``generator``) and the data's normaliser."""
        actor = Actor.fresh(obs, space, self.hidden, generator)
        critic = EnsembleMLP(2, obs.shape[1] + space.shape[0], 1, self.hidden, generator)
        return Trainer(actor, copy.deepcopy(actor.net), critic, copy.deepcopy(critic),
                       torch.optim.Adam(actor.net.parameters(), lr=self.lr),
                       torch.optim.Adam(critic.parameters(), lr=self.lr), self.hidden)

    def _train(self, trainer: Trainer, batch: tuple[torch.Tensor, ...], steps: int,
               generator: torch.Generator, space: gym.spaces.Box) -> None:
        """``steps`` TD3+BC updates on minibatches drawn with replacement from ``batch``
        (standardised obs (N, D), actions (N, A), reward (N, 1), standardised next obs (N, D))."""
        obs, actions, reward, nxt = batch
        actor, critic, critic_target = trainer.actor, trainer.critic, trainer.critic_target
        low, high = actor.center - actor.half, actor.center + actor.half
        actor_params = list(actor.net.parameters())
        pairs = [(list(trainer.actor_target.parameters()), actor_params),
                 (list(critic_target.parameters()), list(critic.parameters()))]
        for _ in range(steps):
            rows = torch.randint(len(obs), (self.batch_size,), generator=generator)
            s, a, r, s2 = obs[rows], actions[rows], reward[rows], nxt[rows]
            with torch.no_grad():
                noise = torch.randn(a.shape, generator=generator) * self.policy_noise
                noise = noise.clamp(-self.noise_clip, self.noise_clip) * actor.half
                a2 = torch.maximum(torch.minimum(actor.squash(trainer.actor_target, s2) + noise, high), low)
                target = r + self.gamma * critic_target(torch.cat([s2, a2], dim=1)).min(dim=0).values
            critic_loss = (critic(torch.cat([s, a], dim=1)) - target).square().mean(dim=(1, 2)).sum()
            trainer.critic_optimiser.zero_grad(set_to_none=True)
            critic_loss.backward()
            trainer.critic_optimiser.step()
            trainer.updates += 1
            if trainer.updates % self.policy_delay:
                continue
            pi = actor.squash(actor.net, s)
            q = critic(torch.cat([s, pi], dim=1))[0]
            lam = self.alpha / q.abs().mean().detach().clamp_min(1e-8)
            actor_loss = -lam * q.mean() + (pi - a).square().mean()
            for p, g in zip(actor_params, torch.autograd.grad(actor_loss, actor_params)):
                p.grad = g  # only the actor's gradients are computed, not the critics'
            trainer.actor_optimiser.step()
            with torch.no_grad():
                for target_params, params in pairs:
                    torch._foreach_lerp_(target_params, params, self.tau)


def actor_arrays(actor: Actor) -> dict[str, np.ndarray]:
    """Sealed mode: ``actor`` as named float32 arrays, ``w{i}`` (d_in, d_out) and ``b{i}`` (d_out,)
    per layer, and its ``mean``, ``std`` (D,), ``center``, ``half`` (A,)."""
    arrays = {f"w{i}": w.detach()[0].numpy().copy() for i, w in enumerate(actor.net.weights)}
    arrays |= {f"b{i}": b.detach()[0, 0].numpy().copy() for i, b in enumerate(actor.net.biases)}
    return arrays | {name: getattr(actor, name).numpy().copy() for name in ("mean", "std", "center", "half")}


def actor_from_arrays(arrays: Mapping[str, np.ndarray], hidden: tuple[int, ...], space: gym.spaces.Box) -> Actor:
    """The :class:`Actor` ``actor_arrays`` wrote, for ``hidden`` layers acting in ``space``; a one-line
    ``ValueError`` for any other names, shapes or a value that is not finite (the arrays come from
    the untrusted worker)."""
    mean = np.asarray(arrays.get("mean"))
    dims = [mean.shape[0] if mean.ndim == 1 else -1, *hidden, space.shape[0]]
    shapes = {f"w{i}": (d_in, d_out) for i, (d_in, d_out) in enumerate(zip(dims[:-1], dims[1:]))}
    shapes |= {f"b{i}": (d_out,) for i, d_out in enumerate(dims[1:])}
    shapes |= {"mean": (dims[0],), "std": (dims[0],), "center": space.shape, "half": space.shape}
    if set(arrays) != set(shapes) or dims[0] < 1:
        raise ValueError(f"an actor's arrays are {', '.join(sorted(shapes))}; "
                         f"got {', '.join(sorted(arrays))}"[:200])
    for name, shape in shapes.items():
        value = np.asarray(arrays[name])
        if value.shape != tuple(shape) or value.dtype.kind != "f" or not np.isfinite(value).all():
            raise ValueError(f"actor array {name!r} must be finite floats of shape {tuple(shape)}, got "
                             f"{value.dtype} {value.shape}")
    net = EnsembleMLP(1, dims[0], dims[-1], hidden, torch.Generator().manual_seed(0))
    with torch.no_grad():
        for i, (w, b) in enumerate(zip(net.weights, net.biases)):
            w.copy_(torch.as_tensor(np.asarray(arrays[f"w{i}"], np.float32))[None])
            b.copy_(torch.as_tensor(np.asarray(arrays[f"b{i}"], np.float32))[None, None])
    tensors = {name: torch.as_tensor(np.asarray(arrays[name], np.float32))
               for name in ("mean", "std", "center", "half")}
    return Actor(net, **tensors)


def relabel(objective: Objective, obs: np.ndarray, actions: np.ndarray, nxt: np.ndarray) -> np.ndarray:
    """(N,) float32 ``objective.fn`` of each data step (decision index 0), in chunks of ``RELABEL_CHUNK``."""
    assert objective.fn is not None
    parts = [np.asarray(objective.fn(obs[i:i + RELABEL_CHUNK], actions[i:i + RELABEL_CHUNK],
                                     nxt[i:i + RELABEL_CHUNK], np.zeros(len(obs[i:i + RELABEL_CHUNK]), np.int64)),
                        np.float32)
             for i in range(0, len(obs), RELABEL_CHUNK)]
    return np.concatenate(parts)
