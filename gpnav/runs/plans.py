"""One planning run from a path on disk, as `gpnav plan` does it: find the map, plan, write
``plan.json`` and ``plan.png`` (``write_plan``, which the per-frame plans use too).

INPUT may be a frame file of `gpnav map` (``frames/frame_NNNNNN.npz``), a map folder (with
``frames/`` and ``summary.json``; ``frame`` picks one, default the last), or any scan input (bag,
PCD, scan NPZ, folder of scans), which is mapped first with ``gpnav.mapping.pipeline.map_scan``.
Without INPUT the newest map folder under ``reports/`` is used. A gpnav map NPZ holds an
``elevation`` array, a scan NPZ ``points``: they are told apart by content, not by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import write_json
from gpnav.config import GpnavConfig, to_dict
from gpnav.errors import InputError
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.document import goal_to_map, plan_document
from gpnav.planning.rrt_star import PlanResult, plan_path
from gpnav.runs.folder import REPORTS, RunFolder, newest_map_folder


@dataclass
class PlanRun:
    """What `gpnav plan` did: the map it used, the result and where it was written."""

    result: PlanResult
    local_map: LocalMap
    source: str  # the map file, or the scan input and frame it was mapped from
    name: str  # used for the default output folder reports/plan-<name>/
    frame: str  # the goal's frame: "world" when the map carries a pose, else "map"
    goal_map_xy: np.ndarray
    out_dir: Path
    plan_json: Path


def _strip_map_prefix(name: str) -> str:
    return name[4:] if name.startswith("map-") and len(name) > 4 else name


def _map_folder_frame(folder: RunFolder, frame: int | None) -> Path:
    if frame is not None:
        path = folder.frames.path(frame)
        if not path.is_file():
            raise InputError(f"no frame {frame} in this map folder", folder.path)
        return path
    frames = folder.frames.files()
    if not frames:
        raise InputError("map folder holds no frames/frame_*.npz", folder.path)
    return frames[-1]


def npz_kind(path: Path) -> str:
    """'map', 'scan' or 'unknown' by the arrays an NPZ holds."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            names = set(npz.files)
    except Exception as exc:
        raise InputError(f"not a readable .npz ({type(exc).__name__})", path) from exc
    if "elevation" in names:
        return "map"
    return "scan" if "points" in names else "unknown"


def _map_from_scan(path: Path, frame: int | None, cfg: GpnavConfig) -> tuple[LocalMap, str]:
    """Map one frame of a scan input (the last by default), as `gpnav map` would save it."""
    from gpnav.ingest.sources import open_source
    from gpnav.mapping.pipeline import map_scan

    source = open_source(path)
    if source.count < 1:
        raise InputError("holds no scan", path)
    k = source.count - 1 if frame is None else int(frame)
    if not 0 <= k < source.count:
        raise InputError(f"no frame {k} (it holds {source.count})", path)
    scan = next(iter(source.scans(range(k, k + 1))))
    # as a saved frame file holds it, so the plan equals the plan from the saved map
    return map_scan(scan, cfg).as_saved(), f"{path} frame {k}"


def load_input_map(
    path: str | Path | None, frame: int | None, cfg: GpnavConfig
) -> tuple[LocalMap, str, str]:
    """The local map named by ``path`` (see the module docstring): (map, source, name)."""
    path = newest_map_folder().path if path is None else Path(path)
    if not path.exists():
        raise InputError("no such file or folder", path)
    if path.is_dir() and RunFolder(path).is_map:
        file = _map_folder_frame(RunFolder(path), frame)
        return LocalMap.load(file), str(file), _strip_map_prefix(path.name)
    if path.is_file() and path.suffix.lower() == ".npz" and npz_kind(path) != "scan":
        run = RunFolder(path.parent.parent)
        if path.parent == run.frames.dir and run.is_map:
            name = f"{_strip_map_prefix(run.path.name)}-{path.stem}"
        else:
            name = path.stem
        return LocalMap.load(path), str(path), name
    local_map, source = _map_from_scan(path, frame, cfg)
    return local_map, source, path.stem


def plan_input(
    path: str | Path | None,
    goal_xy: tuple[float, float],
    cfg: GpnavConfig,
    out_dir: str | Path | None = None,
    frame: int | None = None,
    seed: int | None = None,
) -> PlanRun:
    """Find the map, plan from the robot to ``goal_xy`` (world frame when the map carries a pose,
    else map frame) and write ``plan.json`` and ``plan.png`` into ``out_dir`` (default
    ``reports/plan-<name>/``)."""
    local_map, source, name = load_input_map(path, frame, cfg)
    goal_frame = "world" if local_map.pose is not None else "map"
    goal_map = goal_to_map(goal_xy, local_map, goal_frame)
    result = plan_path(local_map, tuple(goal_map), cfg.planner, cfg.robot, seed=seed)
    out = RunFolder(out_dir if out_dir is not None else REPORTS / f"plan-{name}")
    doc = plan_document(result, local_map, goal_xy, goal_frame, config=to_dict(cfg), source=source)
    write_plan(out.plan_json, doc, local_map, result, figure=out.plan_png)
    return PlanRun(result, local_map, source, name, goal_frame, goal_map, out.path, out.plan_json)


def write_plan(
    path: Path,
    doc: dict[str, Any],
    local_map: LocalMap,
    result: PlanResult,
    figure: Path | None = None,
    compact: bool = False,
) -> None:
    """Write the plan document ``doc`` (``plan_document`` of ``result`` on ``local_map``) at
    ``path``, after its figure at ``figure`` when given, both atomically: the JSON comes last,
    so a plan is done when its JSON is there. ``compact`` writes the JSON on one line (per-frame
    plans: the tree is long)."""
    if figure is not None:
        from gpnav.figures.plan_figure import write_plan_figure

        goal_map = goal_to_map(tuple(doc["goal"]), local_map, str(doc["frame"]))
        write_plan_figure(figure, local_map, result, tuple(goal_map))
    write_json(path, doc, indent=None if compact else 2)
