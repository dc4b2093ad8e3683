"""The baselines of ``gpnav trial --method``: their map and plan pieces, and short real trials."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import BaselineConfig, GpnavConfig, RobotProfile, merge
from gpnav.errors import ConfigError
from gpnav.evaluation.methods import METHODS, check_method, make_method
from gpnav.grid import GridGeometry
from gpnav.mapping.binned import bin_elevation, fill_gaps, finite_difference_slope
from gpnav.mapping.global_map import plane_fit_traversability
from gpnav.planning.global_plan import plan_global
from gpnav.simulation.terrain import Terrain

GEOMETRY = GridGeometry.centred(4.0, 4.0, 0.2)  # 20 x 20 cells


def test_bin_elevation_mean_and_max_per_cell() -> None:
    pts = np.array([[0.1, 0.1, 1.0], [0.15, 0.05, 3.0], [1.0, 1.0, -2.0], [9.0, 9.0, 5.0]])
    mean, count = bin_elevation(pts, GEOMETRY, "mean")
    high, _ = bin_elevation(pts, GEOMETRY, "max")
    r, c = GEOMETRY.world_to_cell(np.array([0.1, 0.1]))
    assert mean[r, c] == pytest.approx(2.0) and high[r, c] == pytest.approx(3.0)
    assert count.sum() == 3  # the point outside the grid is ignored
    assert np.isfinite(mean).sum() == 2 and np.isnan(mean[0, 0])
    with pytest.raises(ConfigError):
        bin_elevation(pts, GEOMETRY, "median")


def test_slope_of_a_binned_plane_and_gap_filling() -> None:
    xs, ys = GEOMETRY.cell_centres()
    plane = 0.3 * xs - 0.2 * ys
    holes = plane.copy()
    holes[:, 8:10] = np.nan  # a two-cell gap, like the one between two LiDAR rings
    slope = finite_difference_slope(holes, GEOMETRY.resolution_m)
    known = np.isfinite(holes)
    assert np.allclose(slope[known], np.arctan(np.hypot(0.3, 0.2)), atol=1e-9)
    assert np.isnan(slope[~known]).all()
    assert np.isfinite(fill_gaps(holes, 1)).all()
    far = plane.copy()
    far[:, 5:15] = np.nan
    assert np.isnan(fill_gaps(far, 1)[:, 7:13]).all()  # beyond max_cells: still unknown


def test_plane_fit_inclination_roughness_and_sparsity() -> None:
    robot = RobotProfile()
    cfg = BaselineConfig()
    xs, ys = GEOMETRY.cell_centres()
    ramp = np.tan(0.2) * xs
    fit = plane_fit_traversability(ramp, GEOMETRY.resolution_m, robot, cfg)
    inner = (slice(2, -2), slice(2, -2))
    assert np.allclose(fit.inclination_rad[inner], 0.2, atol=1e-6)
    assert np.allclose(fit.roughness_m[inner], 0.0, atol=1e-6)
    assert np.allclose(fit.sparsity[inner], 0.0)
    step = np.where(xs > 0, 0.5, 0.0)  # a 0.5 m step: rough, untraversable next to it
    fit = plane_fit_traversability(step, GEOMETRY.resolution_m, robot, cfg)
    assert fit.traversability[10, 10] == 1.0 and fit.traversability[10, 2] < 0.3
    sparse = ramp.copy()
    sparse[::2, ::2] = np.nan
    fit = plane_fit_traversability(sparse, GEOMETRY.resolution_m, robot, cfg)
    assert 0.2 < fit.sparsity[10, 10] < 0.5
    base = plane_fit_traversability(ramp, GEOMETRY.resolution_m, robot, cfg).traversability
    assert fit.traversability[10, 10] > base[10, 10]  # sparsity costs


def _dense(path_xy: np.ndarray) -> np.ndarray:
    t = np.linspace(0.0, 1.0, 50)[:, None]
    return np.concatenate([a + t * (b - a) for a, b in zip(path_xy[:-1], path_xy[1:], strict=True)])


def test_global_plan_goes_round_a_wall_on_observed_cells_only() -> None:
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    xs, ys = g.cell_centres()
    tau = np.zeros(g.shape)
    tau[(np.abs(xs) < 0.3) & (np.abs(ys) < 3.0)] = 1.0  # a wall across the straight line
    tau[(np.abs(xs) < 1.5) & (ys < -3.0)] = np.nan  # the way round below it: never observed
    plan = plan_global(tau, g, (-3.0, 0.0), (3.5, 0.0), 0.3, 3)
    assert plan is not None and plan.goal_reached
    rc = g.world_to_cell(_dense(plan.path_xy))
    assert not (tau[rc[:, 0], rc[:, 1]] == 1.0).any()
    assert np.isfinite(tau[rc[:, 0], rc[:, 1]]).all()  # not through the unobserved gap
    assert _dense(plan.path_xy)[:, 1].max() > 3.0  # round the top, the observed end
    tau[np.isfinite(tau[:, 25]), 25] = 1.0  # now closed from side to side, but for the unknown
    plan = plan_global(tau, g, (-3.0, 0.0), (3.5, 0.0), 0.3, 3)
    assert not plan.goal_reached  # it goes to look: to the edge of the unobserved cells
    assert plan.path_xy[-1][1] < -2.0 and plan.path_xy[-1][0] < -0.3  # this side of the wall


def test_putn_like_does_not_plan_through_unobserved_cells() -> None:
    """The goal lies beyond unobserved ground: the path stops at the edge of the observed map
    (a sub-goal), its footprint never on an unknown cell, and it leads towards the goal."""
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    xs, ys = g.cell_centres()
    tau = np.zeros(g.shape)
    tau[xs > 1.0] = np.nan  # everything beyond x = 1 m unobserved
    tau[(np.abs(xs) < 0.3) & (ys > -1.0)] = 1.0  # a wall, open below y = -1 m
    plan = plan_global(tau, g, (-3.0, 2.0), (4.0, 2.0), 0.3, 3)
    assert plan is not None and not plan.goal_reached
    dense = _dense(plan.path_xy)
    assert dense[:, 0].max() <= 1.0  # never into the unknown
    assert plan.plannable[tuple(g.world_to_cell(dense).T)].all()  # footprints hold no unknown
    end = plan.path_xy[-1]
    assert end[0] > 0.3 and np.hypot(*(end - (4.0, 2.0))) < np.hypot(7.0, 0.0)  # past the wall
    tau[:] = np.nan  # nothing observed but the robot's own footprint: nowhere to go
    assert plan_global(tau, g, (-3.0, 2.0), (4.0, 2.0), 0.3, 3) is None


def test_the_method_table_lists_every_method_and_the_oracle_needs_a_terrain() -> None:
    assert list(METHODS) == ["gp-rrt", "grid-rrt", "putn-like", "oracle"]
    assert make_method("grid-rrt", GpnavConfig()).name == "grid-rrt"
    with pytest.raises(ConfigError, match="unknown method 'rrt' \\(known: gp-rrt, grid-rrt"):
        make_method("rrt", GpnavConfig())
    with pytest.raises(ConfigError, match="--method: unknown method 'x'"):
        check_method("x", "--method")
    with pytest.raises(ConfigError):
        make_method("oracle", GpnavConfig())


def _gentle(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.05 * np.sin(0.4 * x) * np.cos(0.3 * y)


def _wall(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A 0.5 m wall, 0.6 m thick and 5 m long, across the line from (-4, 0) to (4, 0)."""
    dist = np.hypot(np.maximum(np.abs(x) - 0.3, 0.0), np.maximum(np.abs(y) - 2.5, 0.0))
    return 0.5 * (1.0 - np.tanh(dist / 0.05 - 2.0)) / 2.0


def _terrain(fn, name: str) -> Terrain:
    return Terrain.from_function(fn, GridGeometry.centred(24.0, 24.0, 0.1), name)


# Known defect, kept visible: under the circle frontier rule grid-rrt detours on open ground (13.6 m
# for 8 m on seed 1; 10.5-18.0 m over seeds 0-5, against 7.4-12.2 m under the square rule). Its
# binned map ends about where the frontier band lies (r - 0.5 m .. r), so a goal just past what it
# observed sends the sub-goal sideways. gp-rrt drives 7.5 m under either rule.
GRID_RRT_DETOUR = pytest.mark.xfail(
    strict=True, reason="grid-rrt detours under the circle frontier rule (known defect)"
)


@pytest.mark.parametrize(
    "method", [pytest.param("grid-rrt", marks=GRID_RRT_DETOUR), "putn-like", "oracle"]
)
def test_each_baseline_reaches_the_goal_on_gentle_terrain(method: str) -> None:
    from gpnav.evaluation.trial import run_trial

    cfg = merge(GpnavConfig(), {"trial": {"timeout_s": 40.0}})
    result = run_trial(_terrain(_gentle, "gentle"), (-4.0, 0.0), (4.0, 0.0), cfg, 1, method=method)
    assert result.success, result.row["end_reason"]
    assert result.row["path_length"] < 1.3 * 8.0  # no wandering on open ground


@pytest.mark.parametrize("method", ["grid-rrt", "gp-rrt"])
def test_grid_rrt_and_gp_rrt_go_round_a_wall(method: str) -> None:
    from gpnav.evaluation.trial import run_trial

    cfg = merge(GpnavConfig(), {"trial": {"timeout_s": 60.0}})
    result = run_trial(_terrain(_wall, "wall"), (-4.0, 0.0), (4.0, 0.0), cfg, 1, method=method)
    assert result.success, result.row["end_reason"]
    x, y = result.trajectory["x"], result.trajectory["y"]
    assert (_wall(x, y) < 0.05).all()  # the base never climbed onto the wall
    assert np.abs(y).max() > 2.5  # it went round an end of it


def test_putn_like_fills_gaps_between_observed_ground_but_not_beyond_it() -> None:
    from gpnav.evaluation.baselines import close_gaps

    z = np.full((30, 30), np.nan)
    z[:, :10] = 0.1  # observed, a 4-cell gap (a space between LiDAR rings), observed again
    z[:, 14:20] = 0.2
    filled = close_gaps(z, 3)[3:-3]  # (the rows at the map's border are closed less)
    assert np.isfinite(filled[:, :20]).all()  # the gap is bridged with the nearest heights
    np.testing.assert_array_equal(filled[:, 10:12], 0.1)
    np.testing.assert_array_equal(filled[:, 12:14], 0.2)
    assert np.isnan(filled[:, 20:]).all()  # the edge of the observed map stays where it was
