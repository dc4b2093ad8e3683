"""The frame step's stages on the whole scan (``gpnav.mapping.stages`` lists the chain).

The scan is levelled once (``level``); preprocessing, the sight lines and the roughness start
from its levelled returns. The sight lines and the roughness need nothing else: they run on the
background thread beside preprocessing and the fit, and ``await_sight_lines`` waits for them.
"""

from __future__ import annotations

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.grid import GridGeometry
from gpnav.ingest.preprocess import LevelledReturns, level_returns, preprocess_returns
from gpnav.mapping.background import background
from gpnav.mapping.chain import Frame, stage
from gpnav.mapping.fusion import ground_roughness_m2
from gpnav.traversability.negative_obstacles import missing_beam_directions, sight_lines

SightLines = tuple[np.ndarray, np.ndarray, np.ndarray]  # bound, landing, ceiling (H x W, m)
_ROUGHNESS_POINTS = 8192  # returns enough for 0.5 m cells out to 12 m (every k-th of a scan)


def scan_sight_lines(
    returns: LevelledReturns, geometry: GridGeometry, cfg: GpnavConfig
) -> SightLines:
    """The sight lines (``gpnav.traversability.negative_obstacles.sight_lines``: the bound,
    H x W, where each cell's bounding ray ended, and the top of what hides a cell no ray passed
    over) of one scan's levelled returns and missing beams."""
    missing = missing_beam_directions(returns.raw, cfg.lidar) @ returns.rotation.T
    return sight_lines(returns.levelled, geometry, missing, cfg.preprocess.no_return_range_m)


def scan_roughness_m2(returns: LevelledReturns, cfg: GpnavConfig) -> float | None:
    """The roughness of the ground the whole scan saw (``fusion.ground_roughness_m2`` of its
    levelled returns within ``sgp.roughness_range_m``), beyond the range its points are kept;
    from every k-th return, at most ``_ROUGHNESS_POINTS`` (a VLP-16 scan: every 3rd or 4th)."""
    levelled = returns.levelled[:: max(1, len(returns.levelled) // _ROUGHNESS_POINTS)]
    return ground_roughness_m2(levelled, cfg.sgp.roughness_range_m, cfg.preprocess.min_range_m)


def _sight_lines_and_roughness(
    returns: LevelledReturns, geometry: GridGeometry, cfg: GpnavConfig
) -> tuple[SightLines | None, float | None]:
    lines = scan_sight_lines(returns, geometry, cfg) if cfg.preprocess.negative_obstacles else None
    wanted = cfg.sgp.roughness_prior_points > 0
    return lines, scan_roughness_m2(returns, cfg) if wanted else None


@stage(reads=("scan",), writes=("returns",), timing="preprocess")
def level(frame: Frame) -> None:
    """Levels the scan's finite returns, once a frame (``ingest.preprocess``).

    Preprocessing, the sight lines and the roughness all start from them."""
    frame["returns"] = level_returns(frame["scan"], frame.cfg.preprocess)


@stage(reads=("returns",), writes=("pending",), timing="preprocess")
def start_sight_lines(frame: Frame) -> None:
    """Starts the whole scan's sight lines and roughness in the background.

    They need only the levelled returns, so they run beside preprocessing and the fit; None
    when neither is wanted."""
    cfg = frame.cfg
    wanted = cfg.preprocess.negative_obstacles or cfg.sgp.roughness_prior_points > 0
    frame["pending"] = (
        background().submit(_sight_lines_and_roughness, frame["returns"], frame.geometry, cfg)
        if wanted
        else None
    )


@stage(reads=("returns",), writes=("scan_points",), timing="preprocess")
def preprocess(frame: Frame) -> None:
    """Range band, crop, down-sampling, outliers: the scan's points (n, 3)."""
    cfg = frame.cfg
    frame["scan_points"] = preprocess_returns(frame["returns"], cfg.preprocess, cfg.grid)


@stage(reads=("scan_points",), writes=("points", "viewed", "known_drops"), timing="preprocess")
def recall(frame: Frame) -> None:
    """Adds the last scans' points; the cells they viewed; their drops.

    With a memory and a known pose: the last scans' points fill the cells this scan leaves
    empty; ``viewed`` holds the cells an earlier scan would have seen (beyond its blind disc on
    level ground), ``known_drops`` the drops of the last scans (``mapping.memory``)."""
    cfg, memory, pose, geometry = frame.cfg, frame.memory, frame.pose, frame.geometry
    points, viewed, known = frame["scan_points"], None, None
    if memory is not None and pose is not None:
        half_fov = np.deg2rad(cfg.lidar.vertical_fov_deg) / 2
        inner = cfg.robot.sensor_height_m / np.tan(half_fov) + cfg.grid.resolution_m
        viewed = memory.viewed(pose, geometry, inner, cfg.preprocess.max_range_m)
        points = memory.merge(points, pose, geometry)
        known = memory.recall_drops(pose, geometry)
    frame["points"], frame["viewed"], frame["known_drops"] = points, viewed, known


@stage(reads=("pending",), writes=("bound", "landing", "ceiling", "roughness"), timing="preprocess")
def await_sight_lines(frame: Frame) -> None:
    """Waits for the sight lines and the roughness of the whole scan.

    The sight lines (H x W, m): the bound, NaN where unknown; the height at which each cell's
    bounding ray ended; the top of what hides a cell no ray passed over. The roughness: m^2.
    None where not computed. The wait counts to preprocessing: what the fit did not hide."""
    lines, roughness = None, None
    if frame["pending"] is not None:
        lines, roughness = frame["pending"].result()
    frame["bound"], frame["landing"], frame["ceiling"] = lines if lines is not None else (None,) * 3
    frame["roughness"] = roughness


@stage(reads=("drop",))
def remember_drops(frame: Frame) -> None:
    """The memory keeps this frame's drops, not their widening.

    Widened again next frame, they would grow."""
    if frame.memory is not None and frame.pose is not None:
        frame.memory.remember_drops(frame["drop"], frame.pose, frame.geometry)
