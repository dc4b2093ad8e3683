"""Score the frames of a ``gpnav map`` folder against the true surface (``gpnav map --terrain``).

Per posed frame, over the cells whose world position lies on the terrain
(``gpnav.evaluation.accuracy`` places the levelled sensor-frame map in the world):

- ``rmse_m``: elevation RMSE over the cells the map is confident about (sigma <= sigma_crit, the
  cells the uncertainty mask leaves to the planner);
- ``rmse_all_m``: the same over every cell;
- ``coverage_2sigma``: the share of every cell whose true height lies in mu +- 2 sigma (about
  0.95 for a calibrated GP);
- ``cells`` and ``confident_cells``.

The result goes into ``summary.json`` under ``truth``: the terrain, each frame's scores, their
medians, and the frames that could not be scored (no pose).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import write_json
from gpnav.errors import InputError
from gpnav.evaluation.accuracy import true_elevation
from gpnav.grid import map_to_world_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.simulation.terrain import Terrain


def score_frame(local_map: LocalMap, terrain: Terrain) -> dict[str, float | int]:
    """The scores of one posed frame (module docstring); NaN where no cell lies on the terrain."""
    xs, ys = local_map.geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], axis=-1), local_map.pose)
    on_terrain = terrain.inside(world[..., 0], world[..., 1])
    error = np.asarray(local_map["elevation"], float) - true_elevation(local_map, terrain)
    sigma = local_map.sigma
    confident = on_terrain & (sigma <= local_map.sigma_crit_m)

    def rmse(cells: np.ndarray) -> float:
        return float(np.sqrt(np.mean(error[cells] ** 2))) if cells.any() else math.nan

    coverage = np.abs(error[on_terrain]) <= 2.0 * sigma[on_terrain]
    return {
        "rmse_m": rmse(confident),
        "rmse_all_m": rmse(on_terrain),
        "coverage_2sigma": float(np.mean(coverage)) if coverage.size else math.nan,
        "cells": int(on_terrain.sum()),
        "confident_cells": int(confident.sum()),
    }


def _median(values: list[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else None


def score_map_folder(
    map_dir: str | Path, terrain: Terrain, terrain_source: str | None = None
) -> dict[str, Any]:
    """Score every frame file of ``map_dir`` and add the scores to its ``summary.json`` under
    ``truth``; returns that entry. ``InputError`` when no frame has a pose."""
    map_dir = Path(map_dir)
    frames: dict[str, dict[str, float | int]] = {}
    unposed: list[int] = []
    for f in sorted((map_dir / "frames").glob("frame_*.npz")):
        local_map = LocalMap.load(f)
        if local_map.pose is None:
            unposed.append(local_map.frame_index)
            continue
        frames[str(local_map.frame_index)] = score_frame(local_map, terrain)
    if not frames:
        raise InputError(
            "no mapped frame has a pose, so none can be placed on the true terrain", map_dir
        )
    truth = {
        "terrain": terrain_source or terrain.name,
        "frames": frames,
        "frames_without_pose": unposed,
        "median_rmse_m": _median([float(s["rmse_m"]) for s in frames.values()]),
        "median_rmse_all_m": _median([float(s["rmse_all_m"]) for s in frames.values()]),
        "median_coverage_2sigma": _median([float(s["coverage_2sigma"]) for s in frames.values()]),
    }
    summary_path = map_dir / "summary.json"
    try:
        summary = json.loads(summary_path.read_text()) if summary_path.is_file() else {}
    except ValueError as exc:
        raise InputError(f"unreadable JSON ({type(exc).__name__})", summary_path) from exc
    summary["truth"] = _json_safe(truth)
    write_json(summary_path, summary)
    return summary["truth"]


def _json_safe(obj: Any) -> Any:
    """NaN -> None, so summary.json stays strict JSON."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
