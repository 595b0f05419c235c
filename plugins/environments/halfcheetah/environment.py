"""``halfcheetah``: gymnasium's MuJoCo ``HalfCheetah-v5`` with locally generated offline datasets.

Observations ``(17,)`` float64 are the joint positions without the x position (``qpos[1:]``,
8) followed by the joint velocities (``qvel``, 9); ``obs[8]`` is the forward velocity. Actions
``(6,)`` float32 in [-1, 1] are joint torques. Episodes never terminate and are truncated at
1000 steps. The true reward of a step is ``forward velocity − 0.1·‖a‖²`` (docs/environments.md).
Queries are 50-step segments (``query_length``), as in OPRL and B-Pref; the score is D4RL's
normalised score (``reference_returns``: D4RL's random and expert returns).

Datasets (``dataset_steps`` steps per behaviour policy, 1M by default, in 1000-step episodes):
``random`` (uniform actions), ``medium`` (the committed medium SAC policy) and ``medium-expert``
(the ``medium`` episodes of the same seed followed by as many of the expert's). Every episode's
infos keep MuJoCo's ``qpos`` ``(T+1, 9)`` and ``qvel`` ``(T+1, 9)``, so any segment can be put
back into the simulator and re-rendered.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from minari.data_collector import EpisodeBuffer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

from pbrl_bench import (
    Environment,
    EnvironmentDefaults,
    ReferenceValues,
    StepConcatenation,
    line_plot_svg,
    steps_table,
)
from pbrl_bench_plugins.environments.halfcheetah.actor import GYM_ID, SquashedGaussianActor

HORIZON = 1000
DATASET_STEPS = 1_000_000
CTRL_COST = 0.1
FORWARD_VELOCITY = 8  # index of the torso's x-velocity in the observation
POLICY_DIR = Path(__file__).parent / "policies"
BEHAVIOUR = {"random": ("random",), "medium": ("medium",), "medium-expert": ("medium", "expert")}
STREAM = {"random": 0, "medium": 1, "expert": 2}  # each behaviour policy's seed stream
D4RL_REFERENCES = ReferenceValues(random=-280.178953, optimal=12135.0)
"""D4RL's ``REF_MIN_SCORE`` and ``REF_MAX_SCORE`` of HalfCheetah: scores are D4RL-normalised."""


def behaviour_actor(name: str) -> SquashedGaussianActor:
    """The committed behaviour policy ``name`` (``medium`` or ``expert``)."""
    return SquashedGaussianActor.load(POLICY_DIR / f"{name}.npz")


class HalfCheetah(Environment):
    """HalfCheetah-v5 (module docstring): true reward, 1000-step episodes, three datasets.

    Args:
        dataset_steps: steps per behaviour policy in a generated dataset (a multiple of 1000;
            1M as in D4RL; tests build smaller ones into their own data directory, since the
            dataset cache is keyed by environment name, variant and seed only).
    """

    horizon = HORIZON
    r_max = 15.0  # |reward| per step: an expert runs at about 12, its fastest steps at about 15
    feature_dim = 17 + 6 + 17
    feature_of = "state-action"
    dataset_variants = tuple(BEHAVIOUR)
    evaluation_episodes = 10
    query_length = 50  # decisions per queried segment (OPRL, B-Pref)
    # peak RSS (VmHWM) of a `medium-expert` trial's worker, 2545 MiB, plus its sealed worker's,
    # 2056 MiB, in the `paper` run (docs/environments.md)
    trial_memory_mb = 4650
    defaults = EnvironmentDefaults(transition_model="gaussian", labeller="bradley-terry", learner="sb3-sac")

    def __init__(self, dataset_steps: int = DATASET_STEPS):
        if dataset_steps <= 0 or dataset_steps % HORIZON:
            raise ValueError(f"dataset_steps must be a positive multiple of {HORIZON}, got {dataset_steps}")
        self.dataset_steps = dataset_steps

    @property
    def observation_space(self) -> gym.spaces.Box:
        return gym.spaces.Box(-np.inf, np.inf, (17,), np.float64)

    @property
    def action_space(self) -> gym.spaces.Box:
        return gym.spaces.Box(-1.0, 1.0, (6,), np.float32)

    def make(self) -> gym.Env:
        return gym.make(GYM_ID)

    def reference_returns(self) -> ReferenceValues:
        """D4RL's references (no optimal policy is known): score 0 at −280.18, 100 at 12135."""
        return D4RL_REFERENCES

    def features(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """``(obs, action, next obs)`` concatenated: ``(..., 40)`` float32."""
        return StepConcatenation()(obs, actions, next_obs)

    def featurizer(self) -> StepConcatenation:
        return StepConcatenation()

    def reward(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray,
               t: np.ndarray | None = None) -> np.ndarray:
        """``(v + v')/2 − 0.1·‖a‖²``, shape (...): the forward velocities ``v`` of ``obs`` and
        ``v'`` of ``next_obs`` average to the x displacement over the step's 0.05 s, which
        the simulator pays but the observation omits (error measured in docs/environments.md)."""
        velocity = 0.5 * (np.asarray(obs)[..., FORWARD_VELOCITY] + np.asarray(next_obs)[..., FORWARD_VELOCITY])
        return velocity - CTRL_COST * np.square(np.asarray(actions, np.float64)).sum(axis=-1)

    def feasible(self, obs: np.ndarray, actions: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """(...) bool: the action lies in [-1, 1]⁶ and both observations are finite. Whether the
        physics can take ``obs`` to ``next_obs`` is not decidable from observations (the x
        position and the simulator's contact state are not observed), so nothing more is checked."""
        in_box = (np.abs(np.asarray(actions)) <= 1.0).all(axis=-1)
        finite = np.isfinite(np.asarray(obs)).all(axis=-1) & np.isfinite(np.asarray(next_obs)).all(axis=-1)
        return in_box & finite

    def describe(self, obs: Any) -> str:
        o = np.asarray(obs)
        return (f"forward velocity {o[FORWARD_VELOCITY]:+.2f} m/s, torso height {o[0]:+.3f} m, "
                f"torso angle {o[1]:+.3f} rad")

    def render_trajectory(self, observations: np.ndarray, actions: np.ndarray) -> str:
        """A plot of the forward velocity (the reward's main term) and of the torso height per
        step; the steps folded below."""
        o = np.asarray(observations)
        return (line_plot_svg(o[:, FORWARD_VELOCITY], "forward velocity", "m/s")
                + line_plot_svg(o[:, 0], "torso height", "m")
                + steps_table(o, actions, self.describe, lambda a: f"‖a‖² {float(np.square(a).sum()):.2f}"))

    def generate_episodes(self, variant: str, seed: int) -> list[EpisodeBuffer]:
        """``dataset_steps // 1000`` full episodes per behaviour policy of ``variant``, with a
        progress bar; policy ``p``'s actions and reset seeds come from ``default_rng([seed, STREAM[p]])``,
        so ``medium-expert`` starts with exactly the episodes of ``medium``."""
        actors = {name: None if name == "random" else behaviour_actor(name) for name in BEHAVIOUR[variant]}
        episodes: list[EpisodeBuffer] = []
        columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn())
        with Progress(*columns) as progress:
            for name, actor in actors.items():
                task = progress.add_task(f"halfcheetah-{variant} ({name} policy) steps", total=self.dataset_steps)
                rng = np.random.default_rng([seed, STREAM[name]])
                env = self.make()
                for _ in range(self.dataset_steps // HORIZON):
                    episodes.append(self._episode(env, actor, rng, len(episodes)))
                    progress.advance(task, HORIZON)
                env.close()
        return episodes

    def _episode(self, env: gym.Env, actor: SquashedGaussianActor | None, rng: np.random.Generator,
                 index: int) -> EpisodeBuffer:
        """One 1000-step episode: uniform actions when ``actor`` is ``None``, else its samples."""
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        data = env.unwrapped.data
        observations, qpos, qvel = [obs], [data.qpos.copy()], [data.qvel.copy()]
        actions, rewards = [], []
        for _ in range(HORIZON):
            if actor is None:
                action = rng.uniform(-1.0, 1.0, 6).astype(np.float32)
            else:
                action = actor.act(obs[None], rng)[0]
            obs, reward, _, _, _ = env.step(action)
            observations.append(obs)
            qpos.append(data.qpos.copy())
            qvel.append(data.qvel.copy())
            actions.append(action)
            rewards.append(float(reward))
        truncations = np.zeros(HORIZON, bool)
        truncations[-1] = True
        return EpisodeBuffer(
            id=index, observations=np.stack(observations), actions=np.stack(actions),
            rewards=np.asarray(rewards), terminations=np.zeros(HORIZON, bool), truncations=truncations,
            infos={"qpos": np.stack(qpos), "qvel": np.stack(qvel)},
        )
