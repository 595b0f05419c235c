"""Why MiniGrid's ``pi-star-offline`` sits below ``pi-star``: where the learned model is wrong,
what the pessimism costs, and which episodes the planned policy loses.

    python benchmarks/minigrid_offline_optimum.py --seeds 0 1 2 3 4 5 --lambda-T 1 0

Per seed it fits the trial's transition model on the seed's ``d4rl`` data (as the references
trial does, same seed stream), then, on every valid compact state (agent on a free cell, goal on
another, 4 directions) and action, compares the model's mode with the true step
(``vector_step``): the share of wrong next states among forward moves into a wall, forward moves
onto a free cell and turns, and the model's end probability on entering the goal and elsewhere.
For each ``λ_T`` it plans ``pi-star-offline`` (``factored-dp`` on the true reward) and scores it
on the 800 evaluation episodes, split by whether the goal lies in the agent's start room. One
markdown row per (seed, λ_T).
"""

from __future__ import annotations

import argparse

import numpy as np

from pbrl_bench.experiment.config import TrialConfig
from pbrl_bench.experiment.datasets import load_offline
from pbrl_bench.experiment.evaluation import reference_values
from pbrl_bench.trial.loop import Plugins, _fit_transitions, _learner, _seeds, _true_reward
from pbrl_bench_plugins.environments.minigrid_fourrooms import free_cells


def room(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """(N,) room 0-3 of cells (the interior walls are at 9)."""
    return (np.asarray(x) > 9).astype(int) + 2 * (np.asarray(y) > 9).astype(int)


def valid_states() -> np.ndarray:
    """(N, 5) every (x, y, dir, goal x, goal y) with agent and goal on distinct free cells."""
    cells = np.argwhere(free_cells())
    a, g = np.meshgrid(np.arange(len(cells)), np.arange(len(cells)), indexing="ij")
    keep = a != g
    a, g = a[keep], g[keep]
    states = np.repeat(np.column_stack([cells[a], cells[g]]), 4, axis=0)
    return np.column_stack([states[:, :2], np.tile(np.arange(4), len(a)), states[:, 2:]])


def model_errors(env, model, states: np.ndarray) -> dict[str, float]:
    """Share of wrong mode next states by kind of move, and mean end probabilities."""
    step = env.vector_step()
    nxt_table, end_table, _ = model._grid_model
    rows = model.grid.index(states)
    out = {}
    for action in (0, 1, 2):
        actions = np.full(len(states), action)
        true_next, true_end = step(states, actions)
        inside = rows < model.grid.n_states
        target = np.full(len(states), model.grid.n_states)
        target[inside] = nxt_table[rows[inside], action]
        inside &= target < model.grid.n_states  # the mode leaves the grid: wrong
        predicted = np.full_like(true_next, -1)
        predicted[inside] = model.grid.states[target[inside]]
        wrong = ~(predicted == true_next).all(axis=1) | ~inside
        ends = np.where(inside, end_table[np.minimum(rows, model.grid.n_states - 1), action], np.nan)
        if action == 2:
            blocked = (true_next[:, :2] == states[:, :2]).all(axis=1)
            out["wrong: forward into wall"] = wrong[blocked].mean()
            out["wrong: forward onto free cell"] = wrong[~blocked].mean()
            out["P(end) entering goal"] = np.nanmean(ends[true_end])
            out["P(end) elsewhere"] = np.nanmean(ends[~true_end])
        else:
            out.setdefault("wrong: turn", 0.0)
            out["wrong: turn"] += wrong.mean() / 2
    return out


def evaluate_split(env, policy, seed: int) -> dict[str, float]:
    """Success rate and score of ``policy`` on 800 episodes, split by goal in the start room."""
    refs = reference_values(env)
    rng = np.random.default_rng(seed)
    gym_env = env.make_for_models()
    firsts = [gym_env.reset(seed=int(s))[0] for s in rng.integers(2**31, size=800)]
    starts = np.stack([o["state"] if isinstance(o, dict) else o for o in firsts]).astype(np.int64)
    step = env.vector_step()
    obs, done = starts.copy(), np.zeros(len(starts), bool)
    returns = np.zeros(len(starts))
    for t in range(env.horizon):
        actions = policy.act(obs, t, rng)
        nxt, end = step(obs, actions)
        returns += np.where(done, 0.0, env.reward(obs, actions, nxt, t=np.full(len(obs), t)))
        done |= end
        obs = np.where(done[:, None], obs, nxt)
    same = room(starts[:, 0], starts[:, 1]) == room(starts[:, 3], starts[:, 4])
    score = 100 * (returns - refs.random) / (refs.optimal - refs.random)
    return {"success": (returns > 0).mean(), "success, goal in start room": (returns[same] > 0).mean(),
            "success, goal elsewhere": (returns[~same] > 0).mean(), "score": score.mean()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4, 5])
    parser.add_argument("--lambda-T", type=float, nargs="+", default=[1.0, 0.0])
    args = parser.parse_args()
    states = valid_states()
    header = None
    for seed in args.seeds:
        config = TrialConfig(env="minigrid-fourrooms", strategy="references", kind="references", budget=1,
                             seed=seed, dataset="d4rl")
        plugins = Plugins.of(config)
        env = plugins.env
        fit = _fit_transitions(plugins, int(_seeds(seed)["transitions"].integers(2**31)))
        model = fit(load_offline(env, "d4rl", seed), None)
        errors = model_errors(env, model, states)
        learner = _learner(config, plugins, model)
        for lam in args.lambda_T:
            policy = learner.optimize(model, model.objective(base=_true_reward(env), transition_coef=-lam),
                                      seed=seed)
            row = {"seed": seed, "λ_T": lam, **evaluate_split(env, policy, seed), **errors}
            if header is None:
                header = list(row)
                print("| " + " | ".join(header) + " |")
                print("|" + "---|" * len(header))
            print("| " + " | ".join(f"{row[k]:.3f}" if isinstance(row[k], float) else str(row[k])
                                    for k in header) + " |", flush=True)


if __name__ == "__main__":
    main()
