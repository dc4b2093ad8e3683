"""The per-frame map step and the run over a whole input.

``map_scan``: scan -> preprocess (level, crop, down-sample) -> SGP fit -> grid prediction
(elevation, variance, slope) -> flatness, step height, traversability. The CLI (``gpnav map``)
and the closed-loop trial call the same function; a trial passes one ``SGPElevationMap`` for
every frame so each fit warm-starts from the last.

The local map lives in the levelled sensor frame: centred on the sensor, z along gravity and
relative to the sensor, x along the sensor's heading (yaw is not removed).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy import ndimage

from gpnav import __version__
from gpnav.atomic import remove_temporaries, write_json
from gpnav.config import GpnavConfig, to_dict
from gpnav.errors import ConfigError, FitError, GpnavError, InputError
from gpnav.grid import GridGeometry
from gpnav.ingest.preprocess import sensor_range
from gpnav.ingest.scan import Scan, finite_rows
from gpnav.mapping.background import background
from gpnav.mapping.fusion import (
    below_level_mean,
    below_sight_lines,
    cell_statistics,
    contact_points,
    extrapolation_variance,
    fuse_cells,
    ground_roughness_m2,
    hidden_variance_scale,
    truncated_mean,
)
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.memory import PointMemory
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.traversability.features import (
    MAP_ROBOT_KEYS,
    slope_from_gradient,
    traversability_layers,
)
from gpnav.traversability.negative_obstacles import (
    missing_beam_directions,
    negative_obstacles,
    sight_lines,
    unseen_ground,
)

SightLines = tuple[np.ndarray, np.ndarray, np.ndarray]  # bound, landing, ceiling (H x W, m)
STAGES = ("preprocess", "fit", "predict", "traversability", "total")


def grid_geometry(cfg: GpnavConfig) -> GridGeometry:
    """The local map's grid, centred on the sensor."""
    g = cfg.grid
    return GridGeometry.centred(g.width_m, g.height_m, g.resolution_m)


def map_points(
    points: np.ndarray,
    cfg: GpnavConfig,
    model: SGPElevationMap | None = None,
    *,
    stamp_ns: int = 0,
    frame_index: int = 0,
    pose: np.ndarray | None = None,
    sight_line_bounds: Callable[[], SightLines] | None = None,
    known_drops: np.ndarray | None = None,
    viewed: np.ndarray | None = None,
    roughness_m2: Callable[[], float | None] | None = None,
) -> LocalMap:
    """The local map of levelled, cropped points (n, 3), m: fit, predict, traversability.

    ``model`` is fitted in place (warm start); a fresh one is used when None. With
    ``sgp.standing_start`` the wheel-contact plane under the footprint joins the points (turned
    by the pose's roll and pitch when the points were levelled with them). With
    ``sgp.fuse_cells`` each cell's points are fused with the GP's prediction
    (``gpnav.mapping.fusion``); the variance layer is the predictive variance of the cell's
    height. ``sight_line_bounds``, called once the surface is drawn (``map_scan`` computes
    them on another thread during the fit), gives the sight lines of
    ``gpnav.traversability.negative_obstacles`` (H x W, m: the bound, NaN where unknown; the
    height at which each cell's bounding ray ended; the top of what hides a cell no ray passed
    over): unobserved cells are taken below them (``fusion.below_sight_lines``), and those that
    lie a step below the nearest observed ground, in a hole no beam reached or in the shadow of
    an edge are untraversable (layer ``negative_obstacle``), as are the ``known_drops`` (H x W
    bool, from the last scans) that this scan does not observe. With ``viewed`` (H x W bool: the
    cells an earlier scan, whose points these include, would have seen) the unobserved cells of
    the blind disc there that no point lies near are unseen ground (layer ``unseen``,
    ``preprocess.unseen_gap_m``), untraversable with the drops. ``roughness_m2``, called
    likewise, gives the roughness of the ground the whole scan saw (``scan_roughness_m2``):
    the variance of the cells the scan missed is scaled by the output scale shrunk towards it
    (``sgp.roughness_prior_points``, ``fusion.hidden_variance_scale``). The elevation layer
    holds the expected heights of the unobserved cells (no higher than the GP's posterior mean
    about a constant mean, ``sgp.below_level_mean``, then below the sight lines and
    ``fusion.truncated_mean``); the features see the likeliest surface. Stage times (s) are
    in ``LocalMap.timings_s``. Raises ``FitError`` when the frame cannot be fitted.
    """
    model = model if model is not None else SGPElevationMap(cfg.sgp)
    sgp, robot = cfg.sgp, cfg.robot
    t0 = time.perf_counter()
    finite = len(finite_rows(np.asarray(points, dtype=np.float64)))
    if finite < sgp.min_points:  # the standing start adds no evidence of the scan's own
        raise FitError(
            f"only {finite} finite points, at least {sgp.min_points} are needed to fit the map"
        )
    fit_points = points
    contact = None
    if sgp.standing_start:
        roll = pitch = 0.0
        if cfg.preprocess.level and pose is not None and np.all(np.isfinite(pose[3:5])):
            roll, pitch = float(pose[3]), float(pose[4])
        contact = contact_points(
            robot.sensor_height_m, robot.length_m, robot.width_m, sgp.contact_spacing_m, roll, pitch
        )
        fit_points = np.concatenate([points, contact])
    hyper = model.fit(fit_points)
    t1 = time.perf_counter()
    geometry = grid_geometry(cfg)
    xs, ys = geometry.cell_centres()
    mean, variance, gradient, level_mean = model.predict_all(
        np.stack([xs.ravel(), ys.ravel()], axis=1)
    )
    shape = geometry.shape
    elevation = mean.reshape(shape)
    variance = variance.reshape(shape) + hyper.noise_m2  # the height of a cell, not the latent f
    gradient = gradient.reshape(*shape, 2)
    evidence = [(points, sgp.point_sigma_m)]
    if contact is not None:
        evidence.append((contact, sgp.contact_sigma_m))
    observed = np.zeros(geometry.shape, dtype=bool)
    seen = observed
    for cloud, sigma_m in evidence:  # the scan's points, then the wheel-contact plane
        if sgp.fuse_cells:
            elevation, variance, count = fuse_cells(
                elevation, variance, gradient, cloud, geometry, sigma_m
            )
        else:
            count = cell_statistics(cloud, geometry)[0]
        observed = observed | (count > 0)
        if cloud is points:
            seen = observed
    if sgp.extrapolation_slope_factor > 0 and observed.any():
        variance = variance + extrapolation_variance(
            gradient, observed, seen, geometry, sgp.extrapolation_slope_factor
        )
    slope = slope_from_gradient(gradient)
    t2 = time.perf_counter()
    bound_m = landing_m = None
    if sight_line_bounds is not None:
        bound_m, landing_m, ceiling_m = sight_line_bounds()
        t2 = time.perf_counter()
    drop = np.zeros(shape, dtype=bool)
    roll = pitch = 0.0
    if pose is not None and np.all(np.isfinite(pose[3:5])):
        roll, pitch = float(pose[3]), float(pose[4])
    surface = elevation
    if bound_m is not None:
        drop = negative_obstacles(
            elevation,
            observed,
            bound_m,
            geometry,
            robot.step_crit_m,
            cfg.lidar,
            cfg.preprocess.max_range_m,
            float(np.hypot(roll, pitch)),
            landing_m,
        )
        surface = below_sight_lines(elevation, bound_m, ~observed)
    # the cells the scan missed: beyond the range preprocessing keeps, a cell without points
    # may hold returns
    range_m = sensor_range(xs, ys, surface, cfg.preprocess)
    missed = ~observed & (range_m <= cfg.preprocess.max_range_m - geometry.resolution_m / 2**0.5)
    scale = 1.0  # the output scale shrunk towards the scan's roughness, over the fitted one
    if roughness_m2 is not None and sgp.roughness_prior_points > 0:
        scale = hidden_variance_scale(
            hyper.outputscale_m2, roughness_m2(), len(points), sgp.roughness_prior_points
        )
        variance = np.where(missed, variance * scale, variance)
    expected = elevation
    if sgp.below_level_mean:
        expected = below_level_mean(elevation, level_mean.reshape(shape), missed, landing_m)
    if bound_m is not None:
        expected = below_sight_lines(
            expected, bound_m, ~observed, ceiling_m if sgp.cap_behind_returns else None
        )
        if sgp.truncation_spreads > 0:
            deviation = elevation - hyper.mean_at(xs, ys)
            spread_m = float(np.sqrt(np.mean(deviation[seen] ** 2))) if seen.any() else 0.0
            spread_m *= np.sqrt(scale)  # the spread seen is the output scale's twin
            expected = truncated_mean(
                expected, variance, bound_m, missed, sgp.truncation_spreads * spread_m
            )
    if known_drops is not None:
        drop |= known_drops & ~observed
    unseen = np.zeros(shape, dtype=bool)
    if viewed is not None and viewed.any() and cfg.preprocess.unseen_gap_m > 0:
        gap_m = cfg.preprocess.unseen_gap_m
        unseen = unseen_ground(surface, observed, geometry, cfg.lidar, roll, pitch, gap_m, viewed)
    reach = drop
    if drop.any():  # a robot within half its diagonal (and a cell) of the edge has a wheel over
        reach_m = 0.5 * np.hypot(robot.length_m, robot.width_m) + geometry.resolution_m
        radius = int(np.ceil(reach_m / geometry.resolution_m))
        ry, rx = np.mgrid[-radius : radius + 1, -radius : radius + 1]
        reach = ndimage.binary_dilation(drop, structure=rx * rx + ry * ry <= radius * radius)
    if unseen.any():  # no edge, so not a robot's reach: a cell more, for the body beyond the
        # planner's footprint check (a wider margin would leave a robot no room in its own disc)
        reach = reach | ndimage.binary_dilation(unseen, structure=np.ones((3, 3), dtype=bool))
    layers = traversability_layers(
        surface, slope, variance, geometry.resolution_m, cfg.robot, negative_obstacle=reach
    )
    layers["elevation"] = expected  # the expected heights; the features saw the likeliest surface
    layers["drop"] = drop.astype(np.float64)  # before the widening: what the memory keeps
    layers["unseen"] = unseen.astype(np.float64)
    t3 = time.perf_counter()
    return LocalMap(
        geometry=geometry,
        layers=layers,
        stamp_ns=stamp_ns,
        frame_index=frame_index,
        pose=pose,
        hyperparameters={
            **hyper.to_dict(),
            **model.fit_info,
            "contact_points": 0 if contact is None else len(contact),
            "hidden_variance_scale": scale,
            "negative_obstacle_cells": int(reach.sum()),
        },
        config=to_dict(cfg),
        timings_s={"fit": t1 - t0, "predict": t2 - t1, "traversability": t3 - t2},
    )


def map_scan(
    scan: Scan,
    cfg: GpnavConfig,
    model: SGPElevationMap | None = None,
    memory: PointMemory | None = None,
) -> LocalMap:
    """The local map of one scan (see the module docstring); ``model`` warm-starts across frames.

    With ``memory`` and a known pose, cells the scan leaves empty are filled with the points of
    the last scans (``cfg.preprocess.memory_scans``). Raises ``FitError`` when too few points
    survive preprocessing or the fit fails.
    """
    from gpnav.ingest.preprocess import preprocess

    t0 = time.perf_counter()
    waited_s = 0.0
    # the sight lines and the scan's roughness need only the raw scan: they run beside
    # preprocessing and the fit, which takes a map step's time down by about them
    lines_wanted = cfg.preprocess.negative_obstacles
    roughness_wanted = cfg.sgp.roughness_prior_points > 0

    def raw_scan_evidence() -> tuple[SightLines | None, float | None]:
        lines = scan_sight_lines(scan, cfg) if lines_wanted else None
        return lines, scan_roughness_m2(scan, cfg) if roughness_wanted else None

    pending = None
    if lines_wanted or roughness_wanted:
        pending = background().submit(raw_scan_evidence)

    def wait_for_evidence() -> tuple[SightLines | None, float | None]:
        nonlocal waited_s
        started = time.perf_counter()
        result = pending.result()
        waited_s += time.perf_counter() - started
        return result

    points = preprocess(scan, cfg.preprocess, cfg.grid)
    geometry = grid_geometry(cfg)
    viewed = None
    if memory is not None and scan.pose is not None:
        # an earlier scan's beams reach the ground beyond its blind disc on level ground
        half_fov = np.deg2rad(cfg.lidar.vertical_fov_deg) / 2
        inner = cfg.robot.sensor_height_m / np.tan(half_fov) + cfg.grid.resolution_m
        viewed = memory.viewed(scan.pose, geometry, inner, cfg.preprocess.max_range_m)
        points = memory.merge(points, scan.pose, geometry)
    known = None
    if memory is not None and scan.pose is not None:
        known = memory.recall_drops(scan.pose, geometry)
    t1 = time.perf_counter()
    local_map = map_points(
        points,
        cfg,
        model,
        stamp_ns=scan.stamp_ns,
        frame_index=scan.index,
        pose=scan.pose,
        known_drops=known,
        viewed=viewed,
        sight_line_bounds=(lambda: wait_for_evidence()[0]) if lines_wanted else None,
        roughness_m2=(lambda: wait_for_evidence()[1]) if roughness_wanted else None,
    )
    if memory is not None and scan.pose is not None:
        # the drops themselves, not their widening: widened again next frame, they would grow
        memory.remember_drops(local_map["drop"] > 0, scan.pose, local_map.geometry)
    local_map.timings_s["preprocess"] = t1 - t0 + waited_s  # what the fit did not hide
    local_map.timings_s["total"] = time.perf_counter() - t0
    return local_map


def _levelling(scan: Scan, cfg: GpnavConfig) -> tuple[np.ndarray, np.ndarray]:
    """The scan's finite returns (n, 3) and the rotation that levels them as ``preprocess``
    does."""
    from gpnav.grid import levelling_rotation

    raw = finite_rows(np.asarray(scan.points, dtype=np.float64))
    rotation = np.eye(3)
    if cfg.preprocess.level and scan.has_attitude:
        rotation = levelling_rotation(float(scan.roll), float(scan.pitch))
    return raw, rotation


def scan_sight_lines(scan: Scan, cfg: GpnavConfig) -> SightLines:
    """The sight lines (``gpnav.traversability.negative_obstacles.sight_lines``: the bound,
    H x W, where each cell's bounding ray ended, and the top of what hides a cell no ray passed
    over) of one scan's returns and missing beams, levelled as ``preprocess`` levels them."""
    raw, rotation = _levelling(scan, cfg)
    missing = missing_beam_directions(raw, cfg.lidar) @ rotation.T
    return sight_lines(
        raw @ rotation.T, grid_geometry(cfg), missing, cfg.preprocess.no_return_range_m
    )


_ROUGHNESS_POINTS = 8192  # returns enough for 0.5 m cells out to 12 m (every k-th of a scan)


def scan_roughness_m2(scan: Scan, cfg: GpnavConfig) -> float | None:
    """The roughness of the ground the whole scan saw (``fusion.ground_roughness_m2`` of its
    levelled returns within ``sgp.roughness_range_m``), beyond the range its points are kept;
    from every k-th return, at most ``_ROUGHNESS_POINTS`` (a VLP-16 scan: every 3rd or 4th)."""
    raw, rotation = _levelling(scan, cfg)
    raw = raw[:: max(1, len(raw) // _ROUGHNESS_POINTS)]
    return ground_roughness_m2(
        raw @ rotation.T, cfg.sgp.roughness_range_m, cfg.preprocess.min_range_m
    )
