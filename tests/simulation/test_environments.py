"""Environments A and B, the tasks and the per-environment presets."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import GpnavConfig, merge
from gpnav.errors import InputError
from gpnav.simulation import environments
from gpnav.simulation.environments import ENV_PRESETS, TASKS, environment, task


@pytest.mark.parametrize("name", ["A", "B"])
def test_environment_is_deterministic(name: str) -> None:
    first = environment(name)
    assert environment(name.lower()) is first  # cached, case-insensitive
    kept = first.heights.copy()
    environments._environment.cache_clear()
    rebuilt = environment(name)
    assert rebuilt is not first
    assert np.array_equal(rebuilt.heights, kept)
    assert rebuilt.geometry == first.geometry
    with pytest.raises(ValueError):
        rebuilt.heights[0, 0] = 1.0  # the shared cached raster is read-only


def test_unknown_environment_and_task() -> None:
    with pytest.raises(InputError, match="unknown environment 'C'"):
        environment("C")
    with pytest.raises(InputError, match="unknown task"):
        task("T9")
    assert task("t3") is TASKS["T3"]


def test_environment_a_matches_the_description() -> None:
    a = environment("A")
    xmin, xmax, ymin, ymax = a.bounds_xy
    assert xmin <= -10 and xmax >= 10 and ymin <= -10 and ymax >= 10
    assert 1.9 <= a.heights.max() <= 2.3
    xs, ys = a.geometry.cell_centres()
    high = a.heights > 1.0
    assert np.all((ys[high] > 0) & (ys[high] < 10.5))  # the mountain lies north of y = 0
    t1 = TASKS["T1"]
    for xy in (t1.start_xy, t1.goal_xy):
        assert abs(float(a.height(*xy))) < 1e-3  # flat ground at z = 0
    outside = (np.abs(xs) > 11.5) | (np.abs(ys) > 11.5)
    assert np.abs(a.heights[outside]).max() < 1e-3  # the flat apron


def test_environment_b_covers_the_tasks_with_a_margin() -> None:
    b = environment("B")
    xmin, xmax, ymin, ymax = b.bounds_xy
    assert xmin <= -15 - 5 and xmax >= 23 + 5 and ymin <= -9 - 5 and ymax >= 20 + 5
    for t in TASKS.values():
        if t.env == "B":
            assert b.inside(np.array(t.start_xy[0]), np.array(t.start_xy[1]))
            assert b.inside(np.array(t.goal_xy[0]), np.array(t.goal_xy[1]))
    assert b.heights.max() - b.heights.min() > 2.0  # rugged: ridges over undulating ground


def test_tasks_are_the_papers() -> None:
    assert {k: (t.env, t.start_xy, t.goal_xy) for k, t in TASKS.items()} == {
        "T1": ("A", (-8.0, 8.0), (0.0, -4.0)),
        "T2": ("B", (-7.0, -7.0), (3.0, 11.0)),
        "T3": ("B", (-7.0, -7.0), (10.0, 18.0)),
        "T4": ("B", (-13.0, 13.0), (21.0, -7.0)),
    }
    assert TASKS["T2"].straight_length_m == pytest.approx(20.59, abs=0.01)


@pytest.mark.parametrize(
    ("env", "crit", "tau", "iterations", "replan"),
    [("A", 0.5236, 0.6, 1200, 1.8), ("B", 0.436, 0.6, 1000, 1.4)],
)
def test_presets_merge_into_the_config(env, crit, tau, iterations, replan) -> None:
    preset = ENV_PRESETS[env]
    cfg = merge(GpnavConfig(), {k: v for k, v in preset.items() if k in ("robot", "planner")})
    assert cfg.robot.slope_crit_rad == cfg.robot.flatness_crit_rad == crit
    assert cfg.planner.tau_crit == tau and cfg.planner.iterations == iterations
    assert preset["trial"] == {"replan_distance_m": replan}
