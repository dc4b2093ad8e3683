"""One planning run from a path on disk, as `gpnav plan` does it: find the map, plan, write.

INPUT may be a frame file of `gpnav map` (``frames/frame_NNNNNN.npz``), a map folder (with
``frames/`` and ``summary.json``; ``frame`` picks one, default the last), or any scan input (bag,
PCD, scan NPZ, folder of scans), which is mapped first with ``gpnav.mapping.pipeline.map_scan``.
Without INPUT the newest map folder under ``reports/`` is used. A gpnav map NPZ holds an
``elevation`` array, a scan NPZ ``points``: they are told apart by content, not by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gpnav.config import GpnavConfig, to_dict
from gpnav.errors import InputError
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.rrt_star import PlanResult, plan_path
from gpnav.planning.writer import goal_to_map, write_plan

REPORTS = Path("reports")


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


def is_map_folder(path: Path) -> bool:
    """True for a folder of `gpnav map` (``frames/`` beside ``summary.json``)."""
    return (path / "frames").is_dir() and (path / "summary.json").is_file()


def newest_map_folder(reports: Path = REPORTS) -> Path:
    """The map folder under ``reports`` whose summary.json was written last."""
    folders = [p for p in reports.glob("*") if p.is_dir() and is_map_folder(p)]
    if not folders:
        raise InputError("no map folder (with frames/ and summary.json) found; give INPUT", reports)
    return max(folders, key=lambda p: ((p / "summary.json").stat().st_mtime_ns, p.name))


def _strip_map_prefix(name: str) -> str:
    return name[4:] if name.startswith("map-") and len(name) > 4 else name


def _map_folder_frame(folder: Path, frame: int | None) -> Path:
    if frame is not None:
        path = folder / "frames" / f"frame_{frame:06d}.npz"
        if not path.is_file():
            raise InputError(f"no frame {frame} in this map folder", folder)
        return path
    frames = sorted((folder / "frames").glob("frame_*.npz"))
    if not frames:
        raise InputError("map folder holds no frames/frame_*.npz", folder)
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
    local_map = map_scan(scan, cfg)
    # the float32 layers of a saved frame file, so the plan equals the plan from the saved map
    local_map.layers = {n: np.asarray(v, dtype=np.float32) for n, v in local_map.layers.items()}
    if local_map.pose is not None:
        local_map.pose = np.asarray(local_map.pose, dtype=float)
    return local_map, f"{path} frame {k}"


def load_input_map(
    path: str | Path | None, frame: int | None, cfg: GpnavConfig
) -> tuple[LocalMap, str, str]:
    """The local map named by ``path`` (see the module docstring): (map, source, name)."""
    if path is None:
        path = newest_map_folder()
    path = Path(path)
    if not path.exists():
        raise InputError("no such file or folder", path)
    if path.is_dir() and is_map_folder(path):
        file = _map_folder_frame(path, frame)
        return LocalMap.load(file), str(file), _strip_map_prefix(path.name)
    if path.is_file() and path.suffix.lower() == ".npz" and npz_kind(path) != "scan":
        if path.parent.name == "frames" and is_map_folder(path.parent.parent):
            name = f"{_strip_map_prefix(path.parent.parent.name)}-{path.stem}"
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
    out = Path(out_dir) if out_dir is not None else REPORTS / f"plan-{name}"
    plan_json = write_plan(
        out, result, local_map, goal_xy, goal_frame, config=to_dict(cfg), source=source
    )
    return PlanRun(result, local_map, source, name, goal_frame, goal_map, out, plan_json)
