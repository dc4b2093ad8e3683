"""Traversability terms on hand-made grids with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import RobotProfile
from gpnav.errors import ConfigError
from gpnav.grid import GridGeometry
from gpnav.traversability.features import (
    flatness,
    nearest_fill,
    slope_from_gradient,
    step_height,
    traversability,
    traversability_layers,
)

GEOMETRY = GridGeometry.centred(10.0, 10.0, 0.2)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 90.0, 225.0])
def test_flatness_of_a_20_degree_plane_is_20_degrees_everywhere(heading_deg: float) -> None:
    xs, ys = GEOMETRY.cell_centres()
    h = np.radians(heading_deg)
    z = np.tan(np.radians(20.0)) * (np.cos(h) * xs + np.sin(h) * ys) + 1.3
    f = flatness(z, GEOMETRY.resolution_m, 5)
    # borders and corners included: truncated windows still fit the plane exactly
    np.testing.assert_allclose(np.degrees(f), 20.0, atol=1e-6)


def test_flatness_of_level_ground_with_a_bump_is_zero_away_from_it() -> None:
    z = np.zeros(GEOMETRY.shape)
    z[25, 25] = 0.5
    f = flatness(z, GEOMETRY.resolution_m, 5)
    assert f[25, 25] == pytest.approx(0.0, abs=1e-9)  # symmetric window: the bump tilts nothing
    assert f[25, 27] > np.radians(5.0)
    far = np.ones(GEOMETRY.shape, dtype=bool)
    far[22:29, 22:29] = False
    assert np.all(f[far] < 1e-9)


def test_step_height_of_a_30cm_edge_is_found_within_the_window() -> None:
    z = np.where(np.arange(GEOMETRY.width)[None, :] >= 30, 0.3, 0.0) * np.ones(GEOMETRY.shape)
    s = step_height(z, 5)
    cols = np.flatnonzero(np.isclose(np.abs(s[10]), 0.3))
    np.testing.assert_array_equal(cols, [28, 29, 30, 31])  # the two columns either side of it
    # signed: from the low side it is a step up, from the high side a drop
    np.testing.assert_allclose(s[10, 28:32], [0.3, 0.3, -0.3, -0.3])
    assert np.all(s[:, :28] == 0.0) and np.all(s[:, 32:] == 0.0)


@pytest.mark.parametrize("heading_deg", [0.0, 37.0, 135.0])
def test_step_height_of_a_plane_through_the_robot_is_zero(heading_deg: float) -> None:
    """The robot stands on the local plane: a tilted plane has no step (max - min would give
    0.4 m for this 1 m window at 20 deg), and a 0.3 m step on it is still 0.3 m."""
    xs, ys = GEOMETRY.cell_centres()
    h = np.radians(heading_deg)
    z = np.tan(np.radians(20.0)) * (np.cos(h) * xs + np.sin(h) * ys) - 0.7
    np.testing.assert_allclose(step_height(z, 5), 0.0, atol=1e-12)  # borders included
    z[:, 30:] += 0.3
    s = step_height(z, 5)
    np.testing.assert_allclose(s[10, 28], 0.3, atol=1e-12)  # its centre gradient is the plane's
    assert np.abs(s).max() == pytest.approx(0.3, abs=0.3 * np.tan(np.radians(20.0)))
    assert np.allclose(s[:, :27], 0.0, atol=1e-12) and np.allclose(s[:, 33:], 0.0, atol=1e-12)


def test_traversability_counts_a_drop_like_a_step() -> None:
    robot = RobotProfile()
    zero = np.zeros((1, 2))
    step = np.array([[0.2, -0.2]])
    tau = traversability(zero, zero, step, zero, robot)
    assert tau[0, 0] == tau[0, 1] == pytest.approx(robot.weight_step * 0.2 / robot.step_crit_m)


def test_even_or_empty_windows_are_rejected() -> None:
    with pytest.raises(ConfigError, match="odd"):
        step_height(np.zeros((5, 5)), 4)
    with pytest.raises(ConfigError, match="odd"):
        flatness(np.zeros((5, 5)), 0.2, 0)


def test_slope_from_gradient() -> None:
    g = np.array([[np.tan(np.radians(15.0)), 0.0], [0.3, -0.4]])
    np.testing.assert_allclose(slope_from_gradient(g), [np.radians(15.0), np.arctan(0.5)])


def test_traversability_uses_absolute_critical_values_and_the_mask() -> None:
    robot = RobotProfile()
    slope = np.full((2, 3), robot.slope_crit_rad / 2)
    flat = np.full((2, 3), robot.flatness_crit_rad / 4)
    step = np.full((2, 3), robot.step_crit_m / 2)
    sigma = np.zeros((2, 3))
    sigma[1, 2] = robot.sigma_crit_m * 1.01
    tau = traversability(slope, flat, step, sigma, robot)
    expected = robot.weight_slope / 2 + robot.weight_flatness / 4 + robot.weight_step / 2
    np.testing.assert_allclose(tau[0], expected)
    assert tau[1, 2] == 1.0
    # no per-map normalisation: a level, certain map is safe everywhere (not NaN, not 1)
    zero = np.zeros((4, 4))
    np.testing.assert_array_equal(traversability(zero, zero, zero, zero, robot), 0.0)
    # clipped to [0, 1]
    assert traversability(slope * 10, flat * 10, step * 10, sigma * 0, robot).max() == 1.0


def test_traversability_layers_chain_the_terms_and_keep_unknown_cells_unknown() -> None:
    robot = RobotProfile()
    rng = np.random.default_rng(0)
    z = np.cumsum(rng.normal(0, 0.02, (30, 40)), axis=1)
    slope = np.abs(rng.normal(0, 0.1, z.shape))
    variance = np.full(z.shape, 0.01)
    layers = traversability_layers(z, slope, variance, 0.2, robot)
    flat = flatness(z, 0.2, robot.footprint_cells)
    step = step_height(z, robot.footprint_cells)
    np.testing.assert_array_equal(layers["flatness"], flat)
    np.testing.assert_array_equal(layers["step_height"], step)
    np.testing.assert_array_equal(
        layers["traversability"], traversability(slope, flat, step, np.sqrt(variance), robot)
    )
    # unknown cells: filled for the windows, NaN in flatness and step height, masked by variance
    holes = z.copy()
    holes[10:14, 5:9] = np.nan
    var = np.where(np.isfinite(holes), 0.0, 1.0)
    with_holes = traversability_layers(
        holes, np.where(np.isfinite(holes), slope, np.nan), var, 0.2, robot
    )
    known = np.isfinite(holes)
    assert np.isnan(with_holes["flatness"][~known]).all()
    assert np.isnan(with_holes["step_height"][~known]).all()
    assert (with_holes["traversability"][~known] == 1.0).all()
    filled_step = step_height(nearest_fill(holes), robot.footprint_cells)
    np.testing.assert_array_equal(with_holes["step_height"][known], filled_step[known])


def test_map_robot_keys_are_robot_fields() -> None:
    import dataclasses

    from gpnav.traversability.features import MAP_ROBOT_KEYS

    assert set(MAP_ROBOT_KEYS) <= {f.name for f in dataclasses.fields(RobotProfile)}
