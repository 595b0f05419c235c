"""Exact facts of the two tabular environments (docs/environments.md), each checked
against an independent hand-written model rather than the plugin's own matrices."""

from __future__ import annotations

import functools

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench.api import registry
from pbrl_bench.api.errors import PbrlBenchError
from pbrl_bench.experiment.datasets import ensure_dataset, load_offline
from pbrl_bench.experiment.evaluation import optimal_policy, reference_values
from pbrl_bench.mdp.tabular import policy_value

ENVS = pbrl_bench.environments()

# ---------------------------------------------------------------- hand-written models

STAR_ARROWS = {  # s -a-> s', as docs/environments.md describes them
    (0, 0): 1, (1, 1): 0, (1, 0): 2, (2, 1): 1, (1, 3): 3, (3, 2): 1, (1, 2): 4, (4, 3): 1,
}
STAR_REWARD = {0: 0.0, 1: 0.0, 2: 6.0, 3: -1.0, 4: 10.0}
STAR_H = 4  # the paper's H = 3: τ = (s0, a0, …, s3, a3), 4 decisions


def star_next(s: int, a: int) -> dict[int, float]:
    if (s, a) in STAR_ARROWS:
        return {STAR_ARROWS[s, a]: 0.9, s: 0.1}
    return {s: 1.0}


def star_expectimax(s: int, t: int, mean: bool = False, entered: bool = True, horizon: int = STAR_H) -> float:
    """Brute-force expectimax over whole histories (no memo: (4 actions · 2 branches)^4); a
    decision pays the reward of the state it enters (``entered``) or of the state it is taken in."""
    if t == horizon:
        return 0.0
    values = [
        sum(p * ((STAR_REWARD[nxt] if entered else 0.0) + star_expectimax(nxt, t + 1, mean, entered, horizon))
            for nxt, p in star_next(s, a).items())
        for a in range(4)
    ]
    return (0.0 if entered else STAR_REWARD[s]) + (np.mean(values) if mean else max(values))


GRID_REWARD = {(3, 3): 10.0, (0, 2): -1.0, (0, 3): -1.0, (1, 2): -1.0, (1, 3): -1.0, (2, 1): 20.0}
GRID_MOVES = {"up": (-1, 0), "left": (0, -1), "down": (1, 0), "right": (0, 1)}
GRID_ACTIONS = ["up", "left", "down", "right", "stay"]
GRID_WALLED = (2, 1)
GRID_H = 11  # the paper's H = 10, read as Star's: H + 1 decisions


def grid_next(cell: tuple[int, int], action: str) -> dict[tuple[int, int], float]:
    """0.9 to the intended direction, 0.1 shared by the other feasible directions;
    an infeasible intended direction spreads all its mass over the feasible ones."""
    if action == "stay":
        return {cell: 1.0}
    feasible = {}
    for name, (dr, dc) in GRID_MOVES.items():
        r, c = cell[0] + dr, cell[1] + dc
        if 0 <= r < 4 and 0 <= c < 4 and GRID_WALLED not in (cell, (r, c)):
            feasible[name] = (r, c)
    if not feasible:
        return {cell: 1.0}
    if action not in feasible:
        return {target: 1.0 / len(feasible) for target in feasible.values()}
    others = [name for name in feasible if name != action]
    out = {feasible[action]: 0.9 if others else 1.0}
    for name in others:
        out[feasible[name]] = out.get(feasible[name], 0.0) + 0.1 / len(others)
    return out


@functools.cache
def grid_expectimax(cell: tuple[int, int], t: int, mean: bool = False, horizon: int = GRID_H) -> float:
    """Expectimax over (cell, decision); memoised, since 20^10 histories are too many."""
    if t == horizon:
        return 0.0
    values = [
        sum(p * grid_expectimax(nxt, t + 1, mean, horizon) for nxt, p in grid_next(cell, a).items())
        for a in GRID_ACTIONS
    ]
    return GRID_REWARD.get(cell, 0.0) + (float(np.mean(values)) if mean else max(values))


def grid_state(r: int, c: int) -> int:
    return 4 * r + c


# ------------------------------------------------------------------- optimal values

HAND_VALUES = {
    "star-mdp": (star_expectimax(0, 0), star_expectimax(0, 0, mean=True)),
    "gridworld": (grid_expectimax((0, 0), 0), grid_expectimax((0, 0), 0, mean=True)),
}


def test_hand_values_are_plausible():
    # Star: s0 -> s1 -> s4, then staying on s4, pays at most 30 (each entry of s4 pays 10);
    # Gridworld can reach (3,3) by t=6 and stays there to the 11th decision (at most 6 × 10).
    assert 25 < HAND_VALUES["star-mdp"][0] < 30
    assert 30 < HAND_VALUES["gridworld"][0] < 60


@pytest.mark.parametrize("name", ["star-mdp", "gridworld"])
def test_pi_star_value_matches_hand_expectimax(name):
    env = ENVS[name]
    optimal, uniform = HAND_VALUES[name]
    mdp = env.tabular_mdp()
    assert policy_value(mdp, optimal_policy(env).probs) == pytest.approx(optimal, abs=1e-9)
    refs = reference_values(env)
    assert refs.optimal == pytest.approx(optimal, abs=1e-9)
    assert refs.random == pytest.approx(uniform, abs=1e-9)


@pytest.mark.parametrize("name, expectimax, paper_h", [("star-mdp", star_expectimax, 3),
                                                     ("gridworld", grid_expectimax, 10)])
def test_the_horizon_reading_gives_h_plus_1_or_h_decisions(name, expectimax, paper_h):
    start = 0 if name == "star-mdp" else (0, 0)
    for reading, decisions in (("H+1", paper_h + 1), ("H", paper_h)):
        env = registry.environment(name)
        env.use_readings({"horizon": reading})
        assert env.horizon == env.tabular_mdp().horizon == decisions
        assert reference_values(env).optimal == pytest.approx(expectimax(start, 0, horizon=decisions), abs=1e-9)
        with env.make() as gym_env:
            gym_env.reset(seed=0)
            ends = [gym_env.step(0)[3] for _ in range(decisions)]
        assert ends == [False] * (decisions - 1) + [True]


@pytest.mark.parametrize("name", ["star-mdp", "gridworld"])
def test_reference_rows_score_0_and_100(name):
    curve = pbrl_bench.run_trial(
        dict(env=name, strategy="references", kind="references", budget=1, seed=0)
    )
    rows = curve.set_index("strategy")
    assert set(rows.index) == {"pi-star", "pi-star-offline", "random", "pessimism-only", "zero-reward"}
    assert rows.loc["pi-star", "score"] == pytest.approx(100.0, abs=1e-9)
    assert rows.loc["random", "score"] == pytest.approx(0.0, abs=1e-9)
    assert rows.loc["pi-star", "value"] == pytest.approx(HAND_VALUES[name][0], abs=1e-9)
    assert rows.loc["random", "value"] == pytest.approx(HAND_VALUES[name][1], abs=1e-9)
    # the offline reference cannot beat the true optimum
    assert rows.loc["pi-star-offline", "score"] <= 100.0 + 1e-9
    refs = reference_values(ENVS[name])
    assert refs.score(refs.optimal) == pytest.approx(100.0)
    assert refs.score(refs.random) == pytest.approx(0.0)


# -------------------------------------------------------------------- transitions


def test_star_mdp_matrix_matches_the_arrows():
    mdp = ENVS["star-mdp"].tabular_mdp()
    assert mdp.P.shape == (5, 4, 5) and mdp.horizon == 4
    for s in range(5):
        for a in range(4):
            expected = np.zeros(5)
            for nxt, p in star_next(s, a).items():
                expected[nxt] += p
            np.testing.assert_allclose(mdp.P[s, a], expected, err_msg=f"(s{s}, a{a})")
            np.testing.assert_array_equal(mdp.R[s, a], [STAR_REWARD[n] for n in range(5)])  # paid on entry
    np.testing.assert_array_equal(mdp.init, [1, 0, 0, 0, 0])


def test_star_mdp_decision_state_reading_pays_the_state_decided_in():
    env = pbrl_bench.environments()["star-mdp"]
    env.use_readings({"reward": "decision-state"})
    mdp = env.tabular_mdp()
    assert mdp.R.shape == (5, 4) and all(mdp.R[s, a] == STAR_REWARD[s] for s in range(5) for a in range(4))
    assert env.feature_of == "state-action"
    assert reference_values(env).optimal == pytest.approx(star_expectimax(0, 0, entered=False), abs=1e-9)
    assert star_expectimax(0, 0, entered=False) < HAND_VALUES["star-mdp"][0]  # s4 is paid once, not twice
    with pytest.raises(PbrlBenchError, match="reading 'reward' of environment 'star-mdp' must be one of"):
        env.use_readings({"reward": "entered"})


def test_gridworld_hand_computed_rows():
    P = ENVS["gridworld"].tabular_mdp().P
    up, left, down, right, stay = range(5)
    row = P[grid_state(0, 0), right]
    assert row[grid_state(0, 1)] == pytest.approx(0.9)
    assert row[grid_state(1, 0)] == pytest.approx(0.1)
    assert row.sum() == pytest.approx(1.0)
    # (1,1) up: 0.9 up; the wall below leaves left and right to share the 0.1
    row = P[grid_state(1, 1), up]
    assert row[grid_state(0, 1)] == pytest.approx(0.9)
    assert row[grid_state(1, 0)] == pytest.approx(0.05)
    assert row[grid_state(1, 2)] == pytest.approx(0.05)
    assert row[grid_state(2, 1)] == 0.0
    # (3,1) up runs into the wall: its mass goes equally to the feasible left and right
    row = P[grid_state(3, 1), up]
    assert row[grid_state(3, 0)] == pytest.approx(0.5)
    assert row[grid_state(3, 2)] == pytest.approx(0.5)
    # (0,0) up leaves the grid: right and down share it
    row = P[grid_state(0, 0), up]
    assert row[grid_state(0, 1)] == pytest.approx(0.5)
    assert row[grid_state(1, 0)] == pytest.approx(0.5)
    for s in range(16):
        assert P[s, stay, s] == 1.0


def test_gridworld_walled_cell_is_never_entered():
    P = ENVS["gridworld"].tabular_mdp().P
    walled = grid_state(*GRID_WALLED)
    others = [s for s in range(16) if s != walled]
    assert (P[others, :, walled] == 0).all()
    assert (P[walled, :, walled] == 1).all()  # and never left (nothing crosses the wall)


def test_gridworld_matrix_matches_the_hand_model():
    mdp = ENVS["gridworld"].tabular_mdp()
    for s in range(16):
        cell = divmod(s, 4)
        for a, action in enumerate(GRID_ACTIONS):
            expected = np.zeros(16)
            for (r, c), p in grid_next(cell, action).items():
                expected[grid_state(r, c)] += p
            np.testing.assert_allclose(mdp.P[s, a], expected, err_msg=f"{cell} {action}")
            assert mdp.R[s, a] == GRID_REWARD.get(cell, 0.0)


# ----------------------------------------------------------------------- datasets


def test_star_paper_dataset():
    data = load_offline(ENVS["star-mdp"], "paper", 0)
    assert len(data) == 40
    mask = data.mask
    states = data.observations[:, :-1][mask]
    actions = data.actions[mask]
    visited = np.concatenate([states, data.observations[:, 1:][mask]])
    assert not (visited == 4).any(), "the paper dataset must never visit s4"
    assert not ((states == 1) & (actions == 2)).any(), "(s1, a2) must never be tried"
    assert ((states == 1) & (actions == 3)).any() and ((states == 3) & (actions == 2)).any()
    assert ensure_dataset(ENVS["star-mdp"], "paper", 0).total_episodes == 40


def test_star_size_variant_and_bad_variant():
    assert len(load_offline(ENVS["star-mdp"], "size-7", 0)) == 7
    with pytest.raises(PbrlBenchError, match="allowed: paper"):
        load_offline(ENVS["star-mdp"], "medium", 0)


def test_gridworld_paper_dataset():
    data = load_offline(ENVS["gridworld"], "paper", 0)
    assert len(data) == 150
    assert (data.lengths == GRID_H).all()
    assert data.observations.shape == (150, GRID_H + 1) and data.actions.shape == (150, GRID_H)
    assert (data.observations[:, 0] == 0).all()


@pytest.mark.parametrize("name", ["star-mdp", "gridworld"])
def test_datasets_regenerate_identically(name, tmp_path, monkeypatch):
    env = ENVS[name]
    builds = []
    for folder in ("a", "b"):
        monkeypatch.setenv("PBRL_BENCH_DATA", str(tmp_path / folder))
        monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / folder))
        builds.append(load_offline(env, "paper", 3))
        rewards = [ep.rewards for ep in ensure_dataset(env, "paper", 3).iterate_episodes()]
        builds.append(np.concatenate(rewards))
    assert any((tmp_path / "a").rglob("*.hdf5")) and any((tmp_path / "b").rglob("*.hdf5"))
    first, first_rewards, second, second_rewards = builds
    np.testing.assert_array_equal(first.observations, second.observations)
    np.testing.assert_array_equal(first.actions, second.actions)
    np.testing.assert_array_equal(first.lengths, second.lengths)
    np.testing.assert_array_equal(first_rewards, second_rewards)


def test_generate_episodes_depends_on_the_seed():
    env = ENVS["gridworld"]
    a, b, c = (env.generate_episodes("paper", seed) for seed in (0, 0, 1))
    assert [e.observations for e in a] == [e.observations for e in b]
    assert [e.actions for e in a] == [e.actions for e in b]
    assert [e.observations for e in a] != [e.observations for e in c]
