"""The per-frame map step: one scan (or its points) in, one ``LocalMap`` out.

``map_scan``: scan -> the chain of stages ``gpnav.mapping.stages.FRAME_CHAIN`` (level once,
preprocess, recall the memory, SGP fit, grid prediction, per-cell fusion, sight lines, drops,
expected heights, traversability; its module docstring lists them with what each reads and
writes) -> ``LocalMap``. The CLI (``gpnav map``) and the closed-loop trial call the same
function; a trial passes one ``SGPElevationMap`` for every frame so each fit warm-starts from
the last.

The local map lives in the levelled sensor frame: centred on the sensor, z along gravity and
relative to the sensor, x along the sensor's heading (yaw is not removed).
"""

from __future__ import annotations

import time

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.grid import GridGeometry
from gpnav.ingest.scan import Scan
from gpnav.mapping.chain import Frame, chain_timings, run_chain
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.memory import PointMemory
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.mapping.stages import FRAME_CHAIN, MAP_STAGES

STAGES = ("preprocess", "fit", "predict", "traversability", "total")


def grid_geometry(cfg: GpnavConfig) -> GridGeometry:
    """The local map's grid, centred on the sensor."""
    g = cfg.grid
    return GridGeometry.centred(g.width_m, g.height_m, g.resolution_m)


def map_points(
    points: np.ndarray, cfg: GpnavConfig, model: SGPElevationMap | None = None
) -> LocalMap:
    """The local map of levelled, cropped points (n, 3), m: ``MAP_STAGES`` without a scan (no
    sight lines, no roughness of a whole scan, no memory). ``model`` is fitted in place (warm
    start); a fresh one is used when None. Raises ``FitError`` when they cannot be fitted."""
    model = model if model is not None else SGPElevationMap(cfg.sgp)
    frame = Frame(cfg, grid_geometry(cfg), model)
    frame.named.update(points=points, viewed=None, known_drops=None, pending=None)
    run_chain(MAP_STAGES, frame)
    local_map = frame["local_map"]
    local_map.timings_s = chain_timings(MAP_STAGES, frame)
    return local_map


def map_scan(
    scan: Scan,
    cfg: GpnavConfig,
    model: SGPElevationMap | None = None,
    memory: PointMemory | None = None,
) -> LocalMap:
    """The local map of one scan (see the module docstring); ``model`` warm-starts across frames.

    With ``memory`` and a known pose, cells the scan leaves empty are filled with the points of
    the last scans (``cfg.preprocess.memory_scans``). ``LocalMap.timings_s`` holds the seconds
    of ``STAGES``, each the sum of its stages' (``run_chain`` on a ``Frame`` times each stage in
    ``Frame.times_s``). Raises ``FitError`` when too few points survive preprocessing or the
    fit fails.
    """
    t0 = time.perf_counter()
    model = model if model is not None else SGPElevationMap(cfg.sgp)
    frame = Frame(cfg, grid_geometry(cfg), model, memory, scan.pose, scan.stamp_ns, scan.index)
    frame["scan"] = scan
    run_chain(FRAME_CHAIN, frame)
    local_map = frame["local_map"]
    local_map.timings_s = chain_timings(FRAME_CHAIN, frame)
    local_map.timings_s["total"] = time.perf_counter() - t0
    return local_map
