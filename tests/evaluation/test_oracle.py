"""The ground-truth oracle: safety test, shortest safe path, straight-line checks."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import RobotProfile, merge
from gpnav.errors import InputError
from gpnav.evaluation.oracle import (
    oracle_path,
    safety_map,
    surface_length_m,
    unsafe_fraction,
)
from gpnav.grid import GridGeometry
from gpnav.simulation.environments import ENV_PRESETS, TASKS, environment
from gpnav.simulation.terrain import Terrain

GEOMETRY = GridGeometry((101, 121), (-6.0, -5.0), 0.1)  # x in [-6, 6], y in [-5, 5]


def plane(gx: float, gy: float) -> Terrain:
    return Terrain.from_function(lambda x, y: gx * x + gy * y, GEOMETRY, "plane")


def env_robot(env: str) -> RobotProfile:
    return merge(RobotProfile(), ENV_PRESETS[env]["robot"])


def dense(path_xy: np.ndarray, spacing_m: float = 0.02) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path_xy, axis=0), axis=1)
    along = np.concatenate([[0.0], np.cumsum(seg)])
    s = np.linspace(0, along[-1], int(along[-1] / spacing_m) + 2)
    return np.stack([np.interp(s, along, path_xy[:, i]) for i in (0, 1)], axis=-1)


@pytest.mark.parametrize("name", ["T1", "T2", "T3", "T4"])
def test_task_straight_line_is_unsafe_and_a_safe_detour_exists(name: str) -> None:
    t = TASKS[name]
    terrain = environment(t.env)
    robot = env_robot(t.env)
    safety = safety_map(terrain, robot)
    assert safety.is_safe_xy(np.array(t.start_xy)) and safety.is_safe_xy(np.array(t.goal_xy))
    assert unsafe_fraction(safety, t.start_xy, t.goal_xy) > 0.05
    path = oracle_path(terrain, t.start_xy, t.goal_xy, robot)
    assert path is not None
    assert np.allclose(path.path_xy[0], t.start_xy) and np.allclose(path.path_xy[-1], t.goal_xy)
    assert safety.is_safe_xy(dense(path.path_xy)).all()
    assert path.length_m >= path.planar_length_m > t.straight_length_m
    if name == "T2":  # the paper's T2 detour: 38 m against 20.6 m straight
        assert path.length_m > 1.4 * t.straight_length_m


def test_flat_ground_path_is_the_straight_line() -> None:
    robot = RobotProfile()
    terrain = plane(0.0, 0.0)
    path = oracle_path(terrain, (-4.3, -3.1), (4.7, 2.9), robot)
    assert len(path.path_xy) == 2  # shortcutting removed every 8-connected corner
    assert path.length_m == pytest.approx(np.hypot(9.0, 6.0), rel=1e-9)
    assert unsafe_fraction(safety_map(terrain, robot), (-4.3, -3.1), (4.7, 2.9)) == 0.0


def test_length_is_along_the_surface() -> None:
    terrain = plane(0.3, 0.0)
    path = oracle_path(terrain, (-4.0, 0.0), (4.0, 0.0), RobotProfile())
    assert path.length_m == pytest.approx(8.0 * np.hypot(1.0, 0.3), rel=1e-6)
    assert surface_length_m(terrain, np.array([[0.0, 0.0], [0.0, 3.0]])) == pytest.approx(3.0)


def test_slope_and_step_tests() -> None:
    robot = RobotProfile(slope_crit_rad=0.6, step_crit_m=0.3)
    # A plane below the critical slope, in any direction, is safe: the robot stands on it, so its
    # step height (the map's M_zeta) is 0 where max - min would climb 0.39 m to a corner.
    g = np.tan(0.5) / np.sqrt(2)
    inner = (slice(3, -3), slice(3, -3))
    for terrain in (plane(np.tan(0.5), 0.0), plane(g, g)):
        safety = safety_map(terrain, robot)
        assert safety.safe[inner].all()
        np.testing.assert_allclose(safety.step_m, 0.0, atol=1e-9)
    # Steeper than the critical slope: unsafe whatever the step.
    steep = safety_map(plane(np.tan(0.65), 0.0), RobotProfile(slope_crit_rad=0.6, step_crit_m=9))
    assert not steep.safe.any()


@pytest.mark.parametrize("height_m, safe", [(0.25, True), (0.35, False), (-0.35, False)])
def test_a_step_or_a_drop_beyond_the_critical_height_is_unsafe(height_m: float, safe: bool) -> None:
    step = Terrain.from_function(lambda x, y: np.where(x >= 0.1, height_m, 0.0), GEOMETRY, "step")
    robot = RobotProfile(slope_crit_rad=9.0, step_crit_m=0.3)  # the step alone decides
    safety = safety_map(step, robot)
    near = np.abs(safety.geometry.cell_centres()[0][10]) < 0.45  # windows holding the edge
    assert np.abs(safety.step_m[10][near]).max() == pytest.approx(abs(height_m))
    assert safety.safe[10][3:-3].all() == safe


def test_no_safe_path_and_bad_input() -> None:
    wall = Terrain.from_function(
        lambda x, y: 2.0 / (1.0 + np.exp(-8.0 * x)), GEOMETRY, "wall"
    )  # a 2 m cliff across the whole map at x = 0
    robot = RobotProfile()
    assert oracle_path(wall, (-4.0, 0.0), (4.0, 0.0), robot) is None
    assert unsafe_fraction(safety_map(wall, robot), (-4.0, 0.0), (4.0, 0.0)) > 0.0
    assert oracle_path(wall, (0.0, 0.0), (4.0, 0.0), robot) is None  # start on the cliff
    with pytest.raises(InputError, match="start .* outside"):
        oracle_path(wall, (-40.0, 0.0), (4.0, 0.0), robot)


def test_a_diagonal_between_two_unsafe_cells_is_refused() -> None:
    """Two safe halves that touch only at one corner, between two unsafe cells: no path. Open the
    corner by one cell and the path goes through it, on safe cells all the way."""
    from gpnav.evaluation.oracle import SafetyMap, safe_path

    geometry = GridGeometry((20, 20), (0.0, 0.0), 0.2)
    rows, cols = np.mgrid[0:20, 0:20]
    safe = ((rows < 10) & (cols < 10)) | ((rows >= 10) & (cols >= 10))
    zeros = np.zeros(geometry.shape)
    safety = SafetyMap(safe, zeros, zeros, zeros, geometry)
    flat = Terrain(zeros, geometry, "flat")
    start, goal = (0.4, 0.4), (3.4, 3.4)
    assert safe_path(safety, flat, start, goal) is None
    safe[10, 9] = True  # one cell beside the corner: two orthogonal steps, no squeeze
    safety = SafetyMap(safe, zeros, zeros, zeros, geometry)
    path = safe_path(safety, flat, start, goal)
    assert path is not None and safety.is_safe_xy(dense(path.path_xy)).all()
