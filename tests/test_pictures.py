"""Each environment's picture of a trajectory for the labelling page (``render_trajectory``)."""

from __future__ import annotations

import re

import numpy as np
import pytest

import pbrl_bench
from pbrl_bench.api import registry
from pbrl_bench.testing import environment_checks


def env(name: str) -> pbrl_bench.Environment:
    return registry.environment(name)


def points(svg: str) -> list[tuple[float, float]]:
    """The vertices of the path (the one polyline) of a grid picture."""
    (found,) = re.findall(r'<polyline points="([^"]*)"', svg)
    return [tuple(map(float, p.split(","))) for p in found.split()]


def test_gridworld_draws_the_path_through_the_cells_with_their_step_numbers():
    obs, actions = np.array([0, 1, 5, 6, 10, 11, 15, 15]), np.array([3, 2, 3, 2, 3, 2, 4])
    html = env("gridworld").render_trajectory(obs, actions)
    size = 48  # px per cell of a 4x4 grid
    cells = [divmod(int(s), 4) for s in obs]
    assert points(html) == [(c * size + size / 2, r * size + size / 2) for r, c in cells]
    assert ">6,7</text>" in html  # (3, 3) reached at step 6, stayed at 7
    assert ">+10</text>" in html and ">+20</text>" in html and html.count(">-1</text>") == 4
    assert "<td>right</td>" in html and "<td>stay</td>" in html  # the steps below, actions by name


def test_star_mdp_shows_the_state_sequence():
    html = env("star-mdp").render_trajectory(np.array([0, 1, 3, 1, 2]), np.array([0, 3, 2, 0]))
    assert re.findall(r">(s\d)</span>", html) == ["s0", "s1", "s3", "s1", "s2"]
    assert "actions: a0 a3 a2 a0" in html and "s4 +10" in html


def test_sepsis_tabulates_vitals_marks_the_abnormal_ones_and_says_how_it_ended():
    from pbrl_bench_plugins.environments.sepsis import Patient

    sick = Patient(diabetic=0, hr=2, sysbp=1, oxy=0, glu=2, abx=0, vaso=0, vent=0)  # HR high, O2 low
    well = Patient(diabetic=0, hr=1, sysbp=1, oxy=1, glu=2, abx=0, vaso=0, vent=0)
    html = env("sepsis").render_trajectory(np.array([sick.encode(), well.encode()]), np.array([4]))
    assert re.findall(r"<td class=marked>([^<]*)</td>", html) == ["high", "low"]
    assert "<td>antibiotics</td>" in html and "outcome: discharged" in html and "non-diabetic" in html


def test_minigrid_draws_the_rooms_the_goal_and_the_path():
    from pbrl_bench_plugins.environments.minigrid_fourrooms import free_cells

    obs = np.array([[1, 1, 0, 5, 5], [2, 1, 0, 5, 5], [2, 1, 1, 5, 5], [2, 2, 1, 5, 5]])
    html = env("minigrid-fourrooms").render_trajectory(obs, np.array([2, 1, 2]))
    assert html.count('fill="#555"') == (~free_cells()).sum() and html.count('fill="#8fd18f"') == 1
    size = 20  # px per cell of the 19x19 grid
    assert points(html)[-1] == (2 * size + size / 2, 2 * size + size / 2)
    assert "<td>forward</td>" in html


def test_halfcheetah_plots_the_forward_velocity():
    obs = np.zeros((11, 17))
    obs[:, 8] = np.linspace(0, 2, 11)
    html = env("halfcheetah").render_trajectory(obs, np.zeros((10, 6)))
    assert html.count("<svg") == 2 and "forward velocity: mean +1.00 m/s, range [+0.00, +2.00]" in html


def test_the_default_picture_is_an_escaped_table_of_the_steps():
    class Toy(pbrl_bench.Environment):
        def describe(self, obs):
            return f"<b>{int(obs)}</b>"

    for method in ("observation_space", "action_space", "make", "generate_episodes", "features", "reward"):
        setattr(Toy, method, None)
    Toy.__abstractmethods__ = frozenset()
    html = Toy().render_trajectory(np.array([3, 4]), np.array([1]))
    assert "<b>" not in html and "&lt;b&gt;3&lt;/b&gt;" in html and "<td>(end)</td>" in html


@pytest.mark.parametrize("picture, message", [
    ("", "returned str ''; expected non-empty HTML text"),
    ("<SCRIPT>alert(1)</SCRIPT>", "must not return a script"),
])
def test_the_environment_contract_checks_the_picture(picture, message):
    from pbrl_bench_plugins.environments.star_mdp import StarMDP

    class Drawn(StarMDP):
        def render_trajectory(self, observations, actions):
            return picture

    checks = {c.rule: c for c in environment_checks(env("star-mdp"))}
    checks["picture"]()  # the real one passes
    bad = Drawn()
    bad.name = "drawn"
    with pytest.raises(AssertionError, match=re.escape(message)):
        {c.rule: c for c in environment_checks(bad)}["picture"]()
