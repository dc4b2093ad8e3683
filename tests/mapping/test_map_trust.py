"""A map you can trust (issue 10), on real GPyTorch and the project's simulated VLP-16.

Accuracy against a binned mean and a nearest-cell fill, 2-sigma coverage, a fit at the optimum
of the collapsed bound, the standing start, and negative obstacles, on seeded terrains of each
kind (ridged, DEM-like, rough drivable, pits and a cliff).
"""

from __future__ import annotations

import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

from gpnav.config import GpnavConfig, merge
from gpnav.evaluation.accuracy import true_elevation
from gpnav.evaluation.map_accuracy import (
    FrameAccuracy,
    drive_scans,
    fitted_point_sets,
    frame_accuracy,
    scan_set,
)
from gpnav.ingest.preprocess import level_returns, preprocess
from gpnav.mapping.pipeline import grid_geometry, map_scan
from gpnav.mapping.scan_stages import scan_sight_lines
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.simulation.rugged import (
    dem_like_terrain,
    pits_terrain,
    ridged_terrain,
    rough_drivable_terrain,
)

ROOT = Path(__file__).resolve().parents[2]
CFG = merge(GpnavConfig(), {"robot": {"sensor_height_m": 0.8}})  # as the held-out scans


@cache
def _accuracy(
    kind: str, terrain_seed: int = 5, scan_seed: int = 11, sgp: tuple = ()
) -> list[FrameAccuracy]:
    cfg = merge(CFG, {"sgp": dict(sgp)}) if sgp else CFG
    terrain = {"ridged": ridged_terrain, "dem": dem_like_terrain}[kind](seed=terrain_seed)
    model = SGPElevationMap(cfg.sgp)
    rows = []
    for scan in scan_set(terrain, 3, seed=scan_seed, sensor_height_m=0.8):
        local_map = map_scan(scan, cfg, model)
        points = preprocess(scan, CFG.preprocess, CFG.grid)
        rows.append(frame_accuracy(local_map, points, terrain))
    return rows


def _mean(rows: list[FrameAccuracy], name: str) -> float:
    return float(np.mean([getattr(r, name) for r in rows]))


@pytest.mark.parametrize("kind", ["ridged", "dem"])
def test_observed_cells_at_least_as_good_as_the_binned_mean_and_covered(kind: str) -> None:
    rows = _accuracy(kind)
    assert _mean(rows, "gp_observed_m") <= _mean(rows, "binned_observed_m")
    assert _mean(rows, "coverage_observed") >= 0.9


@pytest.mark.parametrize("kind", ["ridged", "dem"])
def test_unobserved_cells_beat_the_nearest_fill(kind: str) -> None:
    rows = _accuracy(kind)
    assert _mean(rows, "gp_unobserved_m") < _mean(rows, "nearest_unobserved_m")


@pytest.mark.parametrize("kind", ["ridged", "dem"])
def test_unobserved_cells_are_covered(kind: str) -> None:
    # the GP's variance alone: 0.65 / 0.52 here (sgp.extrapolation_slope_factor 0)
    assert _mean(_accuracy(kind), "coverage_unobserved") >= 0.9


@pytest.mark.parametrize(("kind", "terrain_seed", "scan_seed"), [("dem", 2, 3), ("ridged", 3, 7)])
def test_unobserved_cells_are_covered_where_a_scan_saw_little_ground(
    kind: str, terrain_seed: int, scan_seed: int
) -> None:
    """Sets with a robot on a knob or a ridge (134-185 points within 5 m in one of the scans):
    the output scale those points give is the roughness of a few metres of crest. With the
    scan's own roughness as its prior (sgp.roughness_prior_points) 0.92 / 0.97; without it
    0.76 / 0.87."""
    assert _mean(_accuracy(kind, terrain_seed, scan_seed), "coverage_unobserved") >= 0.9
    no_prior = (("roughness_prior_points", 0.0),)
    assert _mean(_accuracy(kind, terrain_seed, scan_seed, no_prior), "coverage_unobserved") < 0.9


@pytest.mark.parametrize("kind", ["ridged", "dem"])
def test_unobserved_cells_within_0_7_of_the_nearest_fill(kind: str) -> None:
    # 0.43 / 0.47 here; 0.77 / 0.73 with the cells only lowered to their sight-line bounds
    # (sgp.truncation_spreads 0, cap_behind_returns and below_level_mean off);
    # benchmarks/bench_unobserved.py runs the protocol over other terrain and scan seeds
    rows = _accuracy(kind)
    assert _mean(rows, "gp_unobserved_m") <= 0.7 * _mean(rows, "nearest_unobserved_m")


@pytest.mark.parametrize("make", [ridged_terrain, dem_like_terrain])
def test_warm_fits_reach_the_bound_of_a_converged_fit(make) -> None:
    terrain = make(seed=7)
    model = SGPElevationMap(CFG.sgp)
    converged_cfg = merge(
        CFG.sgp, {"iterations": 500, "tolerance_grad": 1e-9, "tolerance_change": 1e-12}
    )
    for scan in scan_set(terrain, 3, seed=3, sensor_height_m=0.8):
        points = preprocess(scan, CFG.preprocess, CFG.grid)
        model.fit(points)
        converged = SGPElevationMap(converged_cfg)
        converged.fit(points)  # the same seeded subset and inducing inputs
        best = converged.bound()
        assert model.bound() >= best - 0.05 * abs(best)


def test_warm_fits_along_a_drive_over_env_b_reach_the_bound_of_a_converged_fit() -> None:
    """Env B at its preset (300 inducing points), a scan every 1.4 m along T3's line with the
    scan memory, as a trial's plans see them: within 1 % (the issue asks 5 %; L-BFGS from a
    fresh optimiser each frame, before the curvature was kept, was 3 % off at the 4th scan and
    9 % at the 10th)."""
    from gpnav.simulation.environments import ENV_PRESETS

    cfg = merge(GpnavConfig(), ENV_PRESETS["B"])
    tight = {"iterations": 500, "warm_iterations": 500, "tolerance_grad": 1e-10}
    converged_cfg = merge(cfg.sgp, tight | {"tolerance_change": 1e-14})
    warm = SGPElevationMap(cfg.sgp)
    for points in fitted_point_sets(drive_scans("T3", 5), cfg):
        warm.fit(points)
        converged = SGPElevationMap(converged_cfg)
        converged.fit(points)
        best = converged.bound()
        assert warm.bound() >= best - 0.01 * abs(best)


@pytest.mark.parametrize("make", [ridged_terrain, dem_like_terrain, pits_terrain])
def test_sight_line_bound_never_cuts_the_true_ground(make) -> None:
    terrain = make(seed=2)
    for scan in scan_set(terrain, 2, seed=4, sensor_height_m=0.6, spread_m=4.0):
        bound = scan_sight_lines(level_returns(scan, CFG.preprocess), grid_geometry(CFG), CFG)[0]
        from gpnav.mapping.local_map import LocalMap

        empty = LocalMap(grid_geometry(CFG), {}, pose=scan.pose)
        truth = true_elevation(empty, terrain)
        known = np.isfinite(bound)
        # rays share 0.5 deg sectors: a ray may pass a few cm beside a cell centre
        assert np.mean(bound[known] >= truth[known] - 0.05) >= 0.99


def _pose_scan(terrain, x: float, y: float, yaw: float):
    from gpnav.simulation.lidar import Lidar

    return Lidar().scan_at(terrain, x, y, 0.6, yaw=yaw)


_PIT_IN_ONE_SCAN = pytest.mark.xfail(
    strict=True, reason="issue 10: from one scan, the pit's rim strip 1-2 m away stays reachable"
)


@pytest.mark.parametrize(
    ("x", "y", "yaw"),
    [pytest.param(-4.0, -1.5, -1.57, marks=_PIT_IN_ONE_SCAN), (7.2, 0.0, 0.0)],
)
def test_pits_and_the_cliff_are_never_traversable(x: float, y: float, yaw: float) -> None:
    terrain = pits_terrain(seed=0)  # a pit 3.5 m south of the first pose; the cliff at x = 9
    cfg = GpnavConfig()
    scan = _pose_scan(terrain, x, y, yaw)
    local_map = map_scan(scan, cfg)
    truth = true_elevation(local_map, terrain)
    xs, ys = local_map.geometry.cell_centres()
    near = np.hypot(xs, ys) <= 4.5
    ground = -0.6
    deep = near & (truth < ground - 1.0)
    assert deep.sum() > 20
    tau = local_map["traversability"]
    # no deep cell is reachable from the robot over cells the planner would cross
    from scipy import ndimage

    labels, _ = ndimage.label(tau < cfg.planner.tau_crit)
    centre = tuple(s // 2 for s in tau.shape)
    reachable = labels == labels[centre] if labels[centre] else np.zeros_like(deep)
    assert not np.any(reachable & deep)


@pytest.mark.parametrize("seed", [0, 1])
def test_drivable_ground_has_few_negative_obstacles(seed: int) -> None:
    terrain = rough_drivable_terrain(seed)
    scan = _pose_scan(terrain, 1.0, -2.0, 0.4)
    local_map = map_scan(scan, GpnavConfig())
    xs, ys = local_map.geometry.cell_centres()
    near = np.hypot(xs, ys) <= 4.5
    # measured 0-4 % on seeds 0-3 (shadows of dips near the range limit, widened by a footprint)
    assert np.mean(local_map["negative_obstacle"][near] > 0) < 0.05


def test_first_frame_of_a_bag_on_rough_ground_plans(tmp_path: Path) -> None:
    from gpnav.ingest.writers import write_bag

    terrain = rough_drivable_terrain(seed=3)
    scans = scan_set(terrain, 2, seed=8, sensor_height_m=0.6, spread_m=3.0, tilt_rad=0.05)
    bag = write_bag(tmp_path / "rough.bag", scans)
    result = subprocess.run(
        [sys.executable, "-m", "gpnav_cli", "plan", str(bag), "--frame", "0", "--goal", "4,0"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.parametrize("seed", [0, 2, 4])
def test_trials_past_pits_never_tip_or_enter_one(seed: int) -> None:
    """gp-rrt across the pits terrain of seed 2 (a 3.5 m pit on the straight line, another
    beside it): before the drop shadows, grown holes and looks between plans, each of these
    trials tipped into a pit (ground 3.5-5.9 m down under the robot)."""
    import torch

    from gpnav.evaluation.trial import run_trial

    torch.set_num_threads(1)
    terrain = pits_terrain(seed=2)
    result = run_trial(terrain, (-10.0, 1.0), (8.0, 1.0), GpnavConfig(), seed)
    trajectory = result.trajectory
    assert result.row["end_reason"] != "tipped"
    assert terrain.height(trajectory["x"], trajectory["y"]).min() > -1.0  # never over a pit
    assert result.row["max_roll"] < 0.5 and result.row["max_pitch"] < 0.5


@pytest.mark.parametrize(
    ("terrain_seed", "start", "goal", "seed"),
    [
        (8, (-2.0, -9.4), (-0.6, 1.3), 0),  # across the ditch (1.2 m wide, 2 m deep)
        (8, (-2.0, -9.4), (-0.6, 1.3), 1),
        (7, (2.6, 11.7), (0.7, 1.5), 0),  # through a 7 m deep pit
    ],
)
def test_trials_across_a_ditch_or_a_pit_never_tip(terrain_seed, start, goal, seed) -> None:
    """Crossings no earlier test used (the straight line through the ditch or a pit, start and
    goal 2.5 m clear of every drop): each of these trials tipped within 6 s before unseen
    ground, the stop when a look finds its path blocked, and back-ups only over driven ground
    (the ditch lay in the blind disc of a robot pitched nose-up)."""
    import torch

    from gpnav.evaluation.trial import run_trial

    torch.set_num_threads(1)
    terrain = pits_terrain(seed=terrain_seed)
    result = run_trial(terrain, start, goal, GpnavConfig(), seed)
    trajectory = result.trajectory
    assert result.row["end_reason"] != "tipped"
    assert terrain.height(trajectory["x"], trajectory["y"]).min() > -0.8  # never over a drop


def test_each_frame_records_the_scale_on_its_hidden_ground() -> None:
    """dem-like-2 scans 3: the third frame, on a knob, holds 165 points within 5 m; the others
    1,848 and 134 (the second on a flank as rough as the scan around it)."""
    terrain = dem_like_terrain(seed=2)
    model = SGPElevationMap(CFG.sgp)
    scales = [
        map_scan(scan, CFG, model).hyperparameters["hidden_variance_scale"]
        for scan in scan_set(terrain, 3, seed=3, sensor_height_m=0.8)
    ]
    assert scales[0] < 1.3 and scales[1] < 1.3 and scales[2] > 3.0
