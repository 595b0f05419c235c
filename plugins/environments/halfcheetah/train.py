"""Train HalfCheetah's behaviour policies with SAC and export actor snapshots (resumable).

    python -m pbrl_bench_plugins.environments.halfcheetah.train run --dir DIR [--steps 1000000]
    python -m pbrl_bench_plugins.environments.halfcheetah.train export --dir DIR --step N --name medium

``run`` trains SAC (``sbx-rl``, the JAX port of stable-baselines3, with SB3's defaults and
10k random warm-up steps) on ``HalfCheetah-v5``. Every ``--every`` steps it writes a checkpoint
to ``DIR``: the model (``model_<step>.zip``, a few MB), the replay-buffer transitions added since
the previous checkpoint (``buffer_<from>_<to>.npz``, so no file is rewritten and none grows), and
last ``state.json`` naming them, replaced atomically. A killed run started again with the same
command resumes from the last ``state.json`` (it loses the steps since, and is not bit-identical
to an uninterrupted run). After each checkpoint the actor is exported to
``DIR/snapshots/step_<step>.npz`` with a JSON of its measured returns. ``export`` copies one
snapshot into the package as the behaviour policy ``--name`` (``medium`` or ``expert``).

Needs ``sbx-rl`` (``pip install sbx-rl``); nothing else in the package imports it.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

from pbrl_bench_plugins.environments.halfcheetah.actor import GYM_ID, SquashedGaussianActor, episode_returns

POLICY_DIR = Path(__file__).parent / "policies"
BUFFER_FIELDS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")
EVAL_EPISODES = 10
EVAL_SEED = 10_000
LEARNING_STARTS = 10_000

log = logging.getLogger("halfcheetah.train")


def actor_of(model) -> SquashedGaussianActor:
    """The numpy copy of an sbx SAC model's actor (flax ``Dense_0..k`` then mean, log-std heads)."""
    params = model.policy.actor_state.params["params"]
    dense = [params[f"Dense_{i}"] for i in range(len(params))]
    pair = lambda p: (np.asarray(p["kernel"], np.float32), np.asarray(p["bias"], np.float32))  # noqa: E731
    return SquashedGaussianActor(hidden=tuple(pair(p) for p in dense[:-2]), mean=pair(dense[-2]),
                                 log_std=pair(dense[-1]))


def _write_atomic(path: Path, write) -> None:
    """``write(tmp_path)`` then rename onto ``path``, so ``path`` is never half-written."""
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    write(tmp)
    os.replace(tmp, path)


def measure(actor: SquashedGaussianActor, steps: int) -> dict:
    """The JSON record of a snapshot: training steps and true returns over 10 episodes."""
    stochastic = episode_returns(actor, EVAL_EPISODES, EVAL_SEED, stochastic=True)
    deterministic = episode_returns(actor, EVAL_EPISODES, EVAL_SEED, stochastic=False)
    return {"env": GYM_ID, "algorithm": "SAC (sbx-rl, stable-baselines3 defaults)", "training_steps": steps,
            "episodes": EVAL_EPISODES, "eval_seed": EVAL_SEED,
            "return_mean": float(stochastic.mean()), "return_std": float(stochastic.std(ddof=1)),
            "deterministic_return_mean": float(deterministic.mean()),
            "deterministic_return_std": float(deterministic.std(ddof=1))}


def checkpoint(model, directory: Path, state: dict) -> dict:
    """Write the model and the new replay-buffer transitions, then ``state.json``; drop the old model."""
    start, end = state["num_timesteps"], model.num_timesteps
    buffer = model.replay_buffer
    chunk = f"buffer_{start:07d}_{end:07d}.npz"
    _write_atomic(directory / chunk, lambda p: np.savez(p, **{k: getattr(buffer, k)[start:end]
                                                            for k in BUFFER_FIELDS}))
    name = f"model_{end:07d}.zip"
    _write_atomic(directory / name, lambda p: model.save(p))
    new = {**state, "num_timesteps": end, "model": name, "buffer_chunks": [*state["buffer_chunks"], chunk]}
    _write_atomic(directory / "state.json", lambda p: p.write_text(json.dumps(new, indent=1)))
    if state.get("model") and state["model"] != name:
        (directory / state["model"]).unlink(missing_ok=True)
    return new


def resume(directory: Path, env: gym.Env, seed: int, total: int):
    """The SAC model of ``directory``'s last checkpoint with its replay buffer, or a fresh one."""
    os.environ.setdefault("XLA_FLAGS", "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1")
    from sbx import SAC

    state_path = directory / "state.json"
    if not state_path.exists():
        model = SAC("MlpPolicy", env, seed=seed, buffer_size=total, learning_starts=LEARNING_STARTS, verbose=0)
        return model, {"seed": seed, "num_timesteps": 0, "model": None, "buffer_chunks": []}
    state = json.loads(state_path.read_text())
    model = SAC.load(directory / state["model"], env=env, buffer_size=total)
    buffer = model.replay_buffer
    for chunk in state["buffer_chunks"]:
        start, end = (int(x) for x in Path(chunk).stem.split("_")[1:])
        with np.load(directory / chunk) as f:
            for key in BUFFER_FIELDS:
                getattr(buffer, key)[start:end] = f[key]
    buffer.pos = state["num_timesteps"]
    log.info("resumed at step %d from %s", state["num_timesteps"], state["model"])
    return model, state


def run(directory: Path, total: int, every: int, seed: int) -> None:
    """Train to ``total`` steps, checkpointing and exporting a snapshot every ``every`` steps."""
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "snapshots").mkdir(exist_ok=True)
    env = gym.make(GYM_ID)
    model, state = resume(directory, env, seed, total)
    while model.num_timesteps < total:
        chunk = min(every, total - model.num_timesteps)
        started = time.perf_counter()
        model.learn(chunk, reset_num_timesteps=False)
        rate = chunk / (time.perf_counter() - started)
        state = checkpoint(model, directory, state)
        step = model.num_timesteps
        actor = actor_of(model)
        snapshot = directory / "snapshots" / f"step_{step:07d}.npz"
        _write_atomic(snapshot, actor.save)
        record = measure(actor, step)
        snapshot.with_suffix(".json").write_text(json.dumps(record, indent=1))
        log.info("step %d: %.1f steps/s, return %.1f ± %.1f (deterministic %.1f)", step, rate,
                 record["return_mean"], record["return_std"], record["deterministic_return_mean"])


def export(directory: Path, step: int, name: str) -> None:
    """Copy snapshot ``step`` of ``directory`` into the package as behaviour policy ``name``."""
    source = directory / "snapshots" / f"step_{step:07d}.npz"
    shutil.copyfile(source, POLICY_DIR / f"{name}.npz")
    record = json.loads(source.with_suffix(".json").read_text())
    (POLICY_DIR / f"{name}.json").write_text(json.dumps({"name": name, **record}, indent=1) + "\n")
    log.info("exported step %d as %s: return %.1f", step, name, record["return_mean"])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run_p = sub.add_parser("run", help="train (or resume) and export snapshots")
    run_p.add_argument("--dir", type=Path, required=True)
    run_p.add_argument("--steps", type=int, default=1_000_000)
    run_p.add_argument("--every", type=int, default=25_000)
    run_p.add_argument("--seed", type=int, default=0)
    exp_p = sub.add_parser("export", help="copy a snapshot into the package")
    exp_p.add_argument("--dir", type=Path, required=True)
    exp_p.add_argument("--step", type=int, required=True)
    exp_p.add_argument("--name", choices=("medium", "expert"), required=True)
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    if args.command == "run":
        run(args.dir, args.steps, args.every, args.seed)
    else:
        export(args.dir, args.step, args.name)


if __name__ == "__main__":
    main()
