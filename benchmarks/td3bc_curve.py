"""``pi-star-offline`` with ``td3-bc`` on HalfCheetah: D4RL score against gradient steps, and the
cost of a step (not a test; run it niced on a busy machine, one torch thread).

    python benchmarks/td3bc_curve.py --dataset medium --seed 0 --steps 30000 [--alpha 2.5] [--lambda-t 0]
    python benchmarks/td3bc_curve.py --dataset medium-expert --fraction 0.1 ...   # filtered-bc instead
    python benchmarks/td3bc_curve.py --speed            # steps per second of 2x256 and 2x128 only

As the ``references`` trial builds it: the dataset of (``halfcheetah``, dataset, seed), the
``gaussian`` model fitted on it with the trial's transition seed (cached beside the datasets), the
objective ``true reward − λ_T·u_T`` (λ_T the environment's default unless ``--lambda-t`` is given).
One ``td3-bc`` run (``filtered-bc`` keeping the best ``--fraction`` of the episodes, when given) of
``--steps`` gradient steps is taken in pieces of ``--every`` steps, each
continuing the last through the learner's warm start, and its policy's D4RL-normalised score (10
true episodes) is measured after each piece. The data's first relabelling is timed apart (its
``u_T``, which the model remembers for the later pieces, is most of it; a piece's times include its
cheap relabelling). Writes
``benchmarks/curves/td3bc-halfcheetah-<dataset>-<hidden>-alpha<alpha>[-lambdaT<λ_T>]-seed<seed>.csv``
(``filteredbc-…-fraction<fraction>…`` for ``filtered-bc``)
(steps, score, stderr, train wall and CPU seconds) after each piece and prints it. ``--speed``
times ``--speed-steps`` steps of each network size on random data of HalfCheetah's shapes, prints
the FLOPs a step needs, and times the step's matrix products alone (the same shapes and counts, bare
``torch.mm`` calls) for the arithmetic limit of those sizes on this core.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.defaults import resolve
from pbrl_bench.experiment.evaluation import evaluate
from pbrl_bench.trial.loop import Plugins, _fit_transitions, _seeds, _true_reward
from pbrl_bench_plugins.learners.filtered_bc import FilteredBC
from pbrl_bench_plugins.learners.td3_bc import TD3BC, relabel

CURVES = Path(__file__).parent / "curves"
OBS_DIM, ACTION_DIM = 17, 6


def step_matmuls(hidden: tuple[int, ...], batch: int = 256, delay: int = 2) -> list[tuple[int, int, int, float]]:
    """The matrix products of one TD3+BC gradient step as (m, k, n, times per step): the target
    actor and twin target critics forward, the twin critics forward and backward, and every
    ``delay`` steps the actor forward and backward through one critic (the critic's weight
    gradients skipped). A forward is (batch, d_in) @ (d_in, d_out) per layer; a backward adds the
    input's gradient (batch, d_out) @ (d_out, d_in) and the weights' (d_in, batch) @ (batch, d_out)."""
    def layers(dims: list[int]) -> list[tuple[int, int]]:
        return list(zip(dims[:-1], dims[1:]))
    actor, critic = layers([OBS_DIM, *hidden, ACTION_DIM]), layers([OBS_DIM + ACTION_DIM, *hidden, 1])
    products: list[tuple[int, int, int, float]] = []
    for net, forwards, input_grads, weight_grads in ((actor, 1 + 1 / delay, 1 / delay, 1 / delay),
                                                     (critic, 2 + 2 + 1 / delay, 2 + 1 / delay, 2)):
        for d_in, d_out in net:
            products += [(batch, d_in, d_out, forwards), (batch, d_out, d_in, input_grads),
                         (d_in, batch, d_out, weight_grads)]
    return products


def flops_per_step(hidden: tuple[int, ...]) -> float:
    """FLOPs (multiply-adds × 2) of one TD3+BC gradient step: those of its ``step_matmuls``."""
    return sum(2.0 * m * k * n * times for m, k, n, times in step_matmuls(hidden))


def matmul_rate(hidden: tuple[int, ...], seconds: float = 5.0) -> float:
    """GFLOP/s per CPU-second of the step's matrix products alone (``torch.mm`` into preallocated
    outputs, one thread): the arithmetic limit for these network sizes on this core."""
    products = step_matmuls(hidden)
    tensors = [(torch.randn(m, k), torch.randn(k, n), torch.empty(m, n)) for m, k, n, _ in products]
    reps = [max(1, round(4 * times)) for *_, times in products]  # 4 steps' worth, whole products
    per_pass = sum(2.0 * m * k * n * count for (m, k, n, _), count in zip(products, reps))
    passes, cpu = 0, time.process_time()
    while time.process_time() - cpu < seconds:
        for (a, b, out), count in zip(tensors, reps):
            for _ in range(count):
                torch.mm(a, b, out=out)
        passes += 1
    return passes * per_pass / (time.process_time() - cpu) / 1e9


def curve(args: argparse.Namespace, out: Path) -> pd.DataFrame:
    config = TrialConfig(env="halfcheetah", strategy="references", budget=1, seed=args.seed,
                         dataset=args.dataset, kind="references", learner="td3-bc")
    plugins = Plugins.of(config)
    env, settings = plugins.env, resolve(config, plugins.env)
    rngs = _seeds(args.seed)
    start = time.perf_counter()
    model = _fit_transitions(plugins, int(rngs["transitions"].integers(2**31)))(
        load_offline(env, args.dataset, args.seed), None)
    print(f"dataset and model: {time.perf_counter() - start:.0f} s", flush=True)
    lambda_T = settings.lambda_T if args.lambda_t is None else args.lambda_t
    objective = model.objective(base=_true_reward(env), transition_coef=-lambda_T)
    obs, actions, nxt = model.data_transitions(None, np.random.default_rng(0))
    wall, cpu = time.perf_counter(), time.process_time()
    relabel(objective, obs, actions, nxt)
    print(f"relabelling {len(obs)} steps (true reward − λ_T·u_T): {time.perf_counter() - wall:.1f} s wall, "
          f"{time.process_time() - cpu:.1f} s CPU", flush=True)
    learner: TD3BC | FilteredBC
    if args.fraction is None:
        learner, knob = TD3BC(steps=args.every, warm_steps=args.every, alpha=args.alpha,
                              hidden=tuple(args.hidden)), {"alpha": args.alpha}
    else:
        learner, knob = FilteredBC(steps=args.every, warm_steps=args.every, fraction=args.fraction,
                                   hidden=tuple(args.hidden)), {"fraction": args.fraction}
    policy, rows = None, []
    for piece in range(args.steps // args.every):
        wall, cpu = time.perf_counter(), time.process_time()
        policy = learner.optimize(model, objective, warm_start=policy, seed=args.seed * 1000 + piece)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        result = evaluate(env, policy, rngs["evaluation"])
        refs = env.reference_returns()
        rows.append({"dataset": args.dataset, "seed": args.seed, **knob, "lambda_T": lambda_T,
                     "hidden": "x".join(map(str, args.hidden)), "steps": (piece + 1) * args.every,
                     "score": refs.score(result.value),
                     "stderr": 100 * result.stderr / (refs.optimal - refs.random),
                     "train_wall_s": wall, "train_cpu_s": cpu})
        print(pd.DataFrame(rows[-1:]).to_string(index=False, header=piece == 0), flush=True)
        pd.DataFrame(rows).to_csv(out, index=False)  # after each piece, so a stopped run keeps its curve
    return pd.DataFrame(rows)


def speed(steps: int) -> None:
    """Steps per second of 2×256 and 2×128 td3-bc on 100k random steps of HalfCheetah's shapes."""
    import gymnasium as gym

    rng = np.random.default_rng(0)
    n = 100_000
    batch = tuple(torch.as_tensor(x, dtype=torch.float32) for x in (
        rng.normal(size=(n, OBS_DIM)), rng.uniform(-1, 1, (n, ACTION_DIM)), rng.normal(size=(n, 1)),
        rng.normal(size=(n, OBS_DIM))))
    space = gym.spaces.Box(-1.0, 1.0, (ACTION_DIM,), np.float32)
    for hidden in ((256, 256), (128, 128)):
        learner = TD3BC(hidden=hidden)
        generator = torch.Generator().manual_seed(0)
        trainer = learner._fresh(batch[0].numpy(), space, generator)
        learner._train(trainer, batch, 50, generator, space)  # warm-up
        wall, cpu = time.perf_counter(), time.process_time()
        learner._train(trainer, batch, steps, generator, space)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        gflop, limit = flops_per_step(hidden) / 1e9, matmul_rate(hidden)
        print(f"{hidden}: {steps / wall:.1f} steps/s wall, {steps / cpu:.1f} per CPU-second; "
              f"{gflop:.3f} GFLOP a step, so {gflop * steps / cpu:.1f} GFLOP/s achieved; the step's "
              f"matrix products alone {limit:.1f} GFLOP/s, so {gflop * steps / cpu / limit:.0%} of the "
              f"arithmetic limit", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--dataset", default="medium")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--every", type=int, default=2_500)
    parser.add_argument("--alpha", type=float, default=2.5)
    parser.add_argument("--lambda-t", type=float, default=None,
                        help="λ_T of the objective (default: the environment's)")
    parser.add_argument("--fraction", type=float, default=None,
                        help="run filtered-bc keeping this share of the episodes instead of td3-bc")
    parser.add_argument("--hidden", type=int, nargs="+", default=[256, 256])
    parser.add_argument("--speed", action="store_true")
    parser.add_argument("--speed-steps", type=int, default=1000)
    args = parser.parse_args()
    torch.set_num_threads(1)
    if args.speed:
        speed(args.speed_steps)
        return
    CURVES.mkdir(exist_ok=True)
    hidden = "x".join(map(str, args.hidden))
    penalty = "" if args.lambda_t is None else f"-lambdaT{args.lambda_t:g}"
    kind, knob = (("td3bc", f"alpha{args.alpha:g}") if args.fraction is None
                  else ("filteredbc", f"fraction{args.fraction:g}"))
    name = f"{kind}-halfcheetah-{args.dataset}-{hidden}-{knob}{penalty}-seed{args.seed}"
    print(curve(args, CURVES / f"{name}.csv").to_string(index=False))


if __name__ == "__main__":
    main()
