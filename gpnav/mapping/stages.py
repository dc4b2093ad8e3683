"""The frame step as a chain of stages (``gpnav.mapping.chain``): ``FRAME_CHAIN``, in order.

The stages on the whole scan are in ``gpnav.mapping.scan_stages``, the map's here. The local
map lives in the levelled sensor frame: centred on the sensor, z along gravity and relative to
the sensor, x along the sensor's heading (yaw is not removed). ``fused_mean`` is the likeliest
height where points lie, ``surface`` the likeliest surface (what the features see),
``expected`` the expected heights (the map's ``elevation`` layer). Each stage: its name and
summary; what it reads -> what it writes (the ``LocalMap.timings_s`` entry of its time):

 1. level              Levels the scan's finite returns, once a frame (``ingest.preprocess``).
                       scan -> returns (preprocess)
 2. start_sight_lines  Starts the whole scan's sight lines and roughness in the background.
                       returns -> pending (preprocess)
 3. preprocess         Range band, crop, down-sampling, outliers: the scan's points (n, 3).
                       returns -> scan_points (preprocess)
 4. recall             Adds the last scans' points; the cells they viewed; their drops.
                       scan_points -> points viewed known_drops (preprocess)
 5. contact_plane      The wheel-contact plane under the robot (``sgp.standing_start``).
                       - -> contact (fit)
 6. fit                Fits the SGP to the points and the contact plane (warm start).
                       points contact -> hyper (fit)
 7. predict            The GP's mean, height variance, gradient, level mean at each cell.
                       hyper -> gp_mean gp_variance gradient level_mean (predict)
 8. fuse               Fuses each cell's points with the prediction; the cells observed.
                       gp_mean gp_variance gradient points contact -> fused_mean fused_variance
                         observed seen (predict)
 9. extrapolation      Adds the variance of the ground rising on at the slopes seen.
                       fused_variance gradient observed seen -> extrapolated_variance (predict)
10. slope              The slope (rad) of the GP's gradient.
                       gradient -> slope (predict)
11. await_sight_lines  Waits for the sight lines and the roughness of the whole scan.
                       pending -> bound landing ceiling roughness (preprocess)
12. drops              Drops: unobserved cells a step below the ground seen; remembered.
                       fused_mean observed bound landing known_drops -> drop (traversability)
13. surface            The likeliest surface: the unobserved cells below the sight lines.
                       fused_mean observed bound -> surface (traversability)
14. missed             The cells the scan missed within the range preprocessing keeps.
                       surface observed -> missed (traversability)
15. hidden_variance    Scales the missed cells' variance by the scan's roughness.
                       extrapolated_variance missed hyper roughness points -> variance
                         hidden_variance_scale (traversability)
16. expected_height    Expected heights: below level mean, below sight lines, truncated mean.
                       fused_mean level_mean missed landing bound ceiling observed variance seen
                         hyper hidden_variance_scale -> expected (traversability)
17. unseen             Unseen ground: viewed blind-disc cells that no point lies near.
                       surface observed viewed -> unseen (traversability)
18. reach              Widens the drops by the robot's reach and unseen ground by a cell.
                       drop unseen -> reach (traversability)
19. traversability     Slope, flatness, step height and tau of the surface: the map's layers.
                       surface slope variance reach expected drop unseen -> map_layers
                         (traversability)
20. local_map          The ``LocalMap``: layers, hyperparameters, fit record, configuration.
                       map_layers hyper contact hidden_variance_scale reach -> local_map
21. remember_drops     The memory keeps this frame's drops, not their widening.
                       drop -> -
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from gpnav.config import to_dict
from gpnav.errors import FitError
from gpnav.grid import GridGeometry
from gpnav.ingest.preprocess import sensor_range
from gpnav.ingest.scan import finite_rows
from gpnav.mapping.chain import Frame, stage
from gpnav.mapping.fusion import (
    below_level_mean,
    below_sight_lines,
    cell_statistics,
    contact_points,
    extrapolation_variance,
    fuse_cells,
    hidden_variance_scale,
    truncated_mean,
)
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.scan_stages import (
    await_sight_lines,
    level,
    preprocess,
    recall,
    remember_drops,
    start_sight_lines,
)
from gpnav.traversability.features import slope_from_gradient, traversability_layers
from gpnav.traversability.negative_obstacles import negative_obstacles, unseen_ground


def _roll_pitch(pose: np.ndarray | None) -> tuple[float, float]:
    """The pose's roll and pitch (rad); 0 when unknown."""
    if pose is not None and np.all(np.isfinite(pose[3:5])):
        return float(pose[3]), float(pose[4])
    return 0.0, 0.0


@stage(writes=("contact",), timing="fit")
def contact_plane(frame: Frame) -> None:
    """The wheel-contact plane under the robot (``sgp.standing_start``).

    Turned by the pose's roll and pitch when the points were levelled with them; None without
    the standing start."""
    cfg, sgp, robot, pose = frame.cfg, frame.cfg.sgp, frame.cfg.robot, frame.pose
    contact = None
    if sgp.standing_start:
        roll, pitch = _roll_pitch(pose) if cfg.preprocess.level else (0.0, 0.0)
        contact = contact_points(
            robot.sensor_height_m, robot.length_m, robot.width_m, sgp.contact_spacing_m, roll, pitch
        )
    frame["contact"] = contact


@stage(reads=("points", "contact"), writes=("hyper",), timing="fit")
def fit(frame: Frame) -> None:
    """Fits the SGP to the points and the contact plane (warm start).

    The fitted hyperparameters; ``FitError`` with too few finite points."""
    sgp, points, contact = frame.cfg.sgp, frame["points"], frame["contact"]
    finite = len(finite_rows(np.asarray(points, dtype=np.float64)))
    if finite < sgp.min_points:  # the standing start adds no evidence of the scan's own
        raise FitError(
            f"only {finite} finite points, at least {sgp.min_points} are needed to fit the map"
        )
    fit_points = points if contact is None else np.concatenate([points, contact])
    frame["hyper"] = frame.model.fit(fit_points)


@stage(
    reads=("hyper",), writes=("gp_mean", "gp_variance", "gradient", "level_mean"), timing="predict"
)
def predict(frame: Frame) -> None:
    """The GP's mean, height variance, gradient, level mean at each cell.

    The variance is the cell's height's (the latent f's plus the noise), the gradient
    H x W x 2, the level mean the posterior mean about a constant mean."""
    geometry = frame.geometry
    xs, ys = geometry.cell_centres()
    mean, variance, gradient, level_mean = frame.model.predict_all(
        np.stack([xs.ravel(), ys.ravel()], axis=1)
    )
    shape = geometry.shape
    frame["gp_mean"] = mean.reshape(shape)
    frame["gp_variance"] = variance.reshape(shape) + frame["hyper"].noise_m2
    frame["gradient"] = gradient.reshape(*shape, 2)
    frame["level_mean"] = level_mean.reshape(shape)


@stage(
    reads=("gp_mean", "gp_variance", "gradient", "points", "contact"),
    writes=("fused_mean", "fused_variance", "observed", "seen"),
    timing="predict",
)
def fuse(frame: Frame) -> None:
    """Fuses each cell's points with the prediction; the cells observed.

    With ``sgp.fuse_cells`` (``fusion.fuse_cells``), the scan's points then the contact
    plane's; ``seen`` are the cells of the scan's own points."""
    sgp, geometry = frame.cfg.sgp, frame.geometry
    elevation, variance, gradient = frame["gp_mean"], frame["gp_variance"], frame["gradient"]
    points, contact = frame["points"], frame["contact"]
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
    frame["fused_mean"], frame["fused_variance"] = elevation, variance
    frame["observed"], frame["seen"] = observed, seen


@stage(
    reads=("fused_variance", "gradient", "observed", "seen"),
    writes=("extrapolated_variance",),
    timing="predict",
)
def extrapolation(frame: Frame) -> None:
    """Adds the variance of the ground rising on at the slopes seen.

    Away from the observed cells (``fusion.extrapolation_variance``,
    ``sgp.extrapolation_slope_factor``)."""
    sgp, observed, variance = frame.cfg.sgp, frame["observed"], frame["fused_variance"]
    if sgp.extrapolation_slope_factor > 0 and observed.any():
        variance = variance + extrapolation_variance(
            frame["gradient"],
            observed,
            frame["seen"],
            frame.geometry,
            sgp.extrapolation_slope_factor,
        )
    frame["extrapolated_variance"] = variance


@stage(reads=("gradient",), writes=("slope",), timing="predict")
def slope(frame: Frame) -> None:
    """The slope (rad) of the GP's gradient."""
    frame["slope"] = slope_from_gradient(frame["gradient"])


@stage(
    reads=("fused_mean", "observed", "bound", "landing", "known_drops"),
    writes=("drop",),
    timing="traversability",
)
def drops(frame: Frame) -> None:
    """Drops: unobserved cells a step below the ground seen; remembered.

    Cells a step below the nearest observed ground, in a hole no beam reached or in the shadow
    of an edge (``negative_obstacles``), and the last scans' drops that this scan does not
    observe (H x W bool)."""
    cfg, geometry, observed, bound = frame.cfg, frame.geometry, frame["observed"], frame["bound"]
    drop = np.zeros(geometry.shape, dtype=bool)
    roll, pitch = _roll_pitch(frame.pose)
    if bound is not None:
        drop = negative_obstacles(
            frame["fused_mean"],
            observed,
            bound,
            geometry,
            cfg.robot.step_crit_m,
            cfg.lidar,
            cfg.preprocess.max_range_m,
            float(np.hypot(roll, pitch)),
            frame["landing"],
        )
    if frame["known_drops"] is not None:
        drop |= frame["known_drops"] & ~observed
    frame["drop"] = drop


@stage(reads=("fused_mean", "observed", "bound"), writes=("surface",), timing="traversability")
def surface(frame: Frame) -> None:
    """The likeliest surface: the unobserved cells below the sight lines.

    ``fusion.below_sight_lines``; what the features see."""
    elevation, bound = frame["fused_mean"], frame["bound"]
    frame["surface"] = (
        elevation if bound is None else below_sight_lines(elevation, bound, ~frame["observed"])
    )


@stage(reads=("surface", "observed"), writes=("missed",), timing="traversability")
def missed(frame: Frame) -> None:
    """The cells the scan missed within the range preprocessing keeps.

    Beyond that range a cell without points may hold returns."""
    cfg, geometry = frame.cfg, frame.geometry
    xs, ys = geometry.cell_centres()
    range_m = sensor_range(xs, ys, frame["surface"], cfg.preprocess)
    frame["missed"] = ~frame["observed"] & (
        range_m <= cfg.preprocess.max_range_m - geometry.resolution_m / 2**0.5
    )


@stage(
    reads=("extrapolated_variance", "missed", "hyper", "roughness", "points"),
    writes=("variance", "hidden_variance_scale"),
    timing="traversability",
)
def hidden_variance(frame: Frame) -> None:
    """Scales the missed cells' variance by the scan's roughness.

    By the output scale shrunk towards the roughness over the fitted one
    (``sgp.roughness_prior_points``, ``fusion.hidden_variance_scale``)."""
    sgp, variance = frame.cfg.sgp, frame["extrapolated_variance"]
    scale = 1.0
    if sgp.roughness_prior_points > 0:
        scale = hidden_variance_scale(
            frame["hyper"].outputscale_m2,
            frame["roughness"],
            len(frame["points"]),
            sgp.roughness_prior_points,
        )
        variance = np.where(frame["missed"], variance * scale, variance)
    frame["variance"], frame["hidden_variance_scale"] = variance, scale


@stage(
    reads=(
        *("fused_mean", "level_mean", "missed", "landing", "bound", "ceiling", "observed"),
        *("variance", "seen", "hyper", "hidden_variance_scale"),
    ),
    writes=("expected",),
    timing="traversability",
)
def expected_height(frame: Frame) -> None:
    """Expected heights: below level mean, below sight lines, truncated mean.

    The unobserved cells no higher than the GP's posterior mean about a constant mean
    (``sgp.below_level_mean``), then below the sight lines and their truncated mean
    (``fusion.truncated_mean``): the map's elevation layer."""
    sgp, geometry, elevation = frame.cfg.sgp, frame.geometry, frame["fused_mean"]
    missed, landing_m, bound_m = frame["missed"], frame["landing"], frame["bound"]
    expected = elevation
    if sgp.below_level_mean:
        expected = below_level_mean(elevation, frame["level_mean"], missed, landing_m)
    if bound_m is not None:
        ceiling_m = frame["ceiling"] if sgp.cap_behind_returns else None
        expected = below_sight_lines(expected, bound_m, ~frame["observed"], ceiling_m)
        if sgp.truncation_spreads > 0:
            xs, ys = geometry.cell_centres()
            seen = frame["seen"]
            deviation = elevation - frame["hyper"].mean_at(xs, ys)
            spread_m = float(np.sqrt(np.mean(deviation[seen] ** 2))) if seen.any() else 0.0
            spread_m *= np.sqrt(frame["hidden_variance_scale"])  # the output scale's twin
            expected = truncated_mean(
                expected, frame["variance"], bound_m, missed, sgp.truncation_spreads * spread_m
            )
    frame["expected"] = expected


@stage(reads=("surface", "observed", "viewed"), writes=("unseen",), timing="traversability")
def unseen(frame: Frame) -> None:
    """Unseen ground: viewed blind-disc cells that no point lies near.

    The unobserved cells that an earlier scan would have seen, farther than
    ``preprocess.unseen_gap_m`` from any point (``unseen_ground``)."""
    cfg, geometry, viewed = frame.cfg, frame.geometry, frame["viewed"]
    unseen = np.zeros(geometry.shape, dtype=bool)
    if viewed is not None and viewed.any() and cfg.preprocess.unseen_gap_m > 0:
        gap_m = cfg.preprocess.unseen_gap_m
        roll, pitch = _roll_pitch(frame.pose)
        unseen = unseen_ground(
            frame["surface"], frame["observed"], geometry, cfg.lidar, roll, pitch, gap_m, viewed
        )
    frame["unseen"] = unseen


def _widen(mask: np.ndarray, reach_m: float, geometry: GridGeometry) -> np.ndarray:
    """``mask`` widened by ``reach_m`` and a cell (a disc)."""
    radius = int(np.ceil((reach_m + geometry.resolution_m) / geometry.resolution_m))
    ry, rx = np.mgrid[-radius : radius + 1, -radius : radius + 1]
    return ndimage.binary_dilation(mask, structure=rx * rx + ry * ry <= radius * radius)


@stage(reads=("drop", "unseen"), writes=("reach",), timing="traversability")
def reach(frame: Frame) -> None:
    """Widens the drops by the robot's reach and unseen ground by a cell.

    A robot within half its diagonal (and a cell) of a drop has a wheel over it."""
    robot, geometry, drop, unseen = frame.cfg.robot, frame.geometry, frame["drop"], frame["unseen"]
    reach, half_diagonal_m = drop, 0.5 * np.hypot(robot.length_m, robot.width_m)
    if drop.any():  # a robot within half its diagonal (and a cell) of the edge has a wheel over
        reach = _widen(drop, half_diagonal_m, geometry)
    if unseen.any() and frame.cfg.preprocess.unseen_reach and drop.any():
        # unseen ground that joins a drop is taken for the drop's continuation
        labels, _ = ndimage.label(ndimage.binary_dilation(unseen | drop), np.ones((3, 3), bool))
        joined = np.isin(labels, np.unique(labels[drop])) & unseen
        if joined.any():
            reach = reach | _widen(joined, half_diagonal_m, geometry)
    if unseen.any():  # no edge, so not a robot's reach: a cell more, for the body beyond the
        # planner's footprint check (a wider margin would leave a robot no room in its own disc)
        reach = reach | ndimage.binary_dilation(unseen, structure=np.ones((3, 3), dtype=bool))
    frame["reach"] = reach


@stage(
    reads=("surface", "slope", "variance", "reach", "expected", "drop", "unseen"),
    writes=("map_layers",),
    timing="traversability",
)
def traversability(frame: Frame) -> None:
    """Slope, flatness, step height and tau of the surface: the map's layers.

    ``traversability.features``, untraversable within reach; the elevation layer holds the
    expected heights."""
    layers = traversability_layers(
        frame["surface"],
        frame["slope"],
        frame["variance"],
        frame.geometry.resolution_m,
        frame.cfg.robot,
        negative_obstacle=frame["reach"],
    )
    layers["elevation"] = frame["expected"]  # the features saw the likeliest surface
    layers["drop"] = frame["drop"].astype(np.float64)  # before the widening: what memory keeps
    layers["unseen"] = frame["unseen"].astype(np.float64)
    frame["map_layers"] = layers


@stage(
    reads=("map_layers", "hyper", "contact", "hidden_variance_scale", "reach"),
    writes=("local_map",),
)
def local_map(frame: Frame) -> None:
    """The ``LocalMap``: layers, hyperparameters, fit record, configuration."""
    contact = frame["contact"]
    frame["local_map"] = LocalMap(
        geometry=frame.geometry,
        layers=frame["map_layers"],
        stamp_ns=frame.stamp_ns,
        frame_index=frame.frame_index,
        pose=frame.pose,
        hyperparameters={
            **frame["hyper"].to_dict(),
            **frame.model.fit_info,
            "contact_points": 0 if contact is None else len(contact),
            "hidden_variance_scale": frame["hidden_variance_scale"],
            "negative_obstacle_cells": int(frame["reach"].sum()),
        },
        config=to_dict(frame.cfg),
    )


SCAN_STAGES = (level, start_sight_lines, preprocess, recall)
MAP_STAGES = (
    *(contact_plane, fit, predict, fuse, extrapolation, slope, await_sight_lines),
    *(drops, surface, missed, hidden_variance, expected_height, unseen, reach, traversability),
    local_map,
)
FRAME_CHAIN = (*SCAN_STAGES, *MAP_STAGES, remember_drops)
