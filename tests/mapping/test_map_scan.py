"""End to end on real GPyTorch: simulated VLP-16 scans of known terrains -> map_scan -> layers."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import GpnavConfig, merge
from gpnav.evaluation.accuracy import (
    coverage_2sigma,
    elevation_rmse,
    observed_cells,
    true_elevation,
)
from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.ingest.preprocess import preprocess
from gpnav.mapping.local_map import LAYERS, OPTIONAL_LAYERS, LocalMap
from gpnav.mapping.pipeline import map_points, map_scan
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.simulation.sample import sample_terrain
from gpnav.simulation.terrain import Terrain

# The fixture's poses tilt the sensor freely over the ground, which a robot standing on it
# could not: no standing start here (tests/mapping/test_map_trust.py tests it on real poses).
CFG = merge(GpnavConfig(), {"sgp": {"standing_start": False}})


def _plane(angle_deg: float) -> Terrain:
    g = np.tan(np.radians(angle_deg))
    return Terrain.from_function(lambda x, y: g * x, GridGeometry.centred(40.0, 40.0, 0.1), "plane")


def _observed(scan, local_map: LocalMap) -> np.ndarray:
    return observed_cells(preprocess(scan, CFG.preprocess, CFG.grid), local_map.geometry)


def test_sample_terrain_rmse_and_calibration(make_scan) -> None:
    terrain = sample_terrain()
    model = SGPElevationMap(CFG.sgp)
    for index, (x, y, yaw, roll, pitch) in enumerate(
        [(1.0, 2.0, 0.3, 0.05, -0.08), (1.4, 2.2, 0.35, 0.02, -0.1)]
    ):
        scan = make_scan(terrain, x, y, yaw, roll, pitch, index=index)
        local_map = map_scan(scan, CFG, model)
        cells = _observed(scan, local_map)
        assert cells.sum() > 300
        assert elevation_rmse(local_map, terrain, cells) <= 0.05
        assert coverage_2sigma(local_map, terrain, cells) >= 0.90
    assert local_map.hyperparameters["warm"] is True
    assert set(local_map.layers) == {*LAYERS, *OPTIONAL_LAYERS}
    assert all(v.shape == (50, 50) for v in local_map.layers.values())
    assert set(local_map.timings_s) == {"preprocess", "fit", "predict", "traversability", "total"}


def test_slope_of_a_15_degree_plane(make_scan) -> None:
    terrain = _plane(15.0)
    scan = make_scan(terrain, 0.0, 0.0, yaw=0.7, roll=0.05, pitch=0.1)
    local_map = map_scan(scan, CFG)
    cells = _observed(scan, local_map)
    slope_deg = np.degrees(local_map["slope"][cells])
    assert np.max(np.abs(slope_deg - 15.0)) <= 1.0


def test_flatness_of_a_20_degree_plane(make_scan) -> None:
    terrain = _plane(20.0)
    scan = make_scan(terrain, 0.0, 0.0, yaw=-0.4)
    local_map = map_scan(scan, CFG)
    cells = _observed(scan, local_map)
    flatness_deg = np.degrees(local_map["flatness"][cells])
    assert np.max(np.abs(flatness_deg - 20.0)) <= 1.0


def test_a_30cm_step_edge_is_flagged_at_the_right_cells(make_scan) -> None:
    edge_x = 3.0
    terrain = Terrain.from_function(
        lambda x, y: np.where(x >= edge_x, 0.3, 0.0), GridGeometry.centred(40.0, 40.0, 0.05), "step"
    )
    scan = make_scan(terrain, 0.0, 0.0)
    local_map = map_scan(scan, CFG)
    xs, ys = local_map.geometry.cell_centres()
    step = local_map["step_height"]
    radius = np.hypot(xs, ys)
    seen = (radius > 2.4) & (radius < 4.8)  # the scanned annulus (the sensor is 0.6 m high)
    near = seen & (np.abs(xs - edge_x) <= 0.2) & (np.abs(ys) <= 2.0)  # cells either side of it
    # the low side, a window and more away (beyond the edge only one ring reaches the top)
    far = seen & (xs <= edge_x - 1.0)
    assert near.sum() > 10 and far.sum() > 100
    # The GP (lengthscale about 1 m) smooths the 0.3 m step into a ramp, and the robot standing
    # on a ramp stands on its plane: the step height (relative to that plane) stays small away
    # from the edge and the slope term flags the edge (measured: slope 0.38 rad at the edge).
    # Cells holding points keep their own heights (issue 10's per-cell fusion), so at the edge
    # the step height sees part of the step (measured up to 0.24 m), never more than it.
    assert np.all(np.abs(step[far]) <= 0.5 * CFG.robot.step_crit_m)
    assert np.all(np.abs(step[near]) <= CFG.robot.step_crit_m)
    assert np.median(local_map["slope"][near]) > 0.25
    tau = local_map["traversability"]
    assert np.median(tau[near]) > np.median(tau[far]) + 0.2


@pytest.mark.parametrize("factor", [0.0, 1.0])
def test_cells_far_from_every_point_are_masked(factor: float) -> None:
    # bumpy ground seen only in the half-plane x < 0
    cfg = merge(CFG, {"sgp": {"extrapolation_slope_factor": factor}})
    rng = np.random.default_rng(0)
    xy = rng.uniform([-5.0, -5.0], [0.0, 5.0], size=(1500, 2))
    z = 0.2 * np.sin(1.5 * xy[:, 0]) * np.cos(1.2 * xy[:, 1]) + rng.normal(0, 0.01, len(xy))
    local_map = map_points(np.column_stack([xy, z]), cfg)
    xs, _ = local_map.geometry.cell_centres()
    sigma, tau = local_map.sigma, local_map["traversability"]
    far = xs > 4.0  # back at the learned prior, whatever sigma_crit says of it
    h = local_map.hyperparameters
    prior = np.sqrt(h["outputscale_m2"] + h["noise_m2"])
    if factor == 0.0:
        np.testing.assert_allclose(sigma[far], prior, rtol=0.02)
    else:  # the ground may go on at the slopes seen at x = 0: more uncertain the farther out
        assert np.all(sigma[far] >= 0.98 * prior)
        assert np.median(sigma[xs > 4.5]) > np.median(sigma[(xs > 2.0) & (xs < 2.5)])
    assert np.all(tau[far][sigma[far] > cfg.robot.sigma_crit_m] == 1.0)
    seen = xs < -0.5
    assert np.all(sigma[seen] < cfg.robot.sigma_crit_m)


def test_pose_and_true_elevation_agree_with_the_frame(make_scan) -> None:
    terrain = sample_terrain()
    scan = make_scan(terrain, -2.0, 3.0, yaw=1.2)
    local_map = map_scan(scan, CFG)
    np.testing.assert_allclose(local_map.pose, scan.pose)
    truth = true_elevation(local_map, terrain)
    xs, ys = local_map.geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], -1), scan.pose)
    assert truth[10, 40] == pytest.approx(
        terrain.height(world[10, 40, 0], world[10, 40, 1]) - scan.pose[2]
    )
