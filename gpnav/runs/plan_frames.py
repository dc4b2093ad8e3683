"""Plans for every selected frame of a run, as `gpnav plan --frames` does it.

INPUT is a map folder of `gpnav map` (its ``frames/frame_NNNNNN.npz`` are planned on) or a scan
input (bag, PCD, scan NPZ, folder of scans): then each frame is mapped and planned in one pass
over the input (``map_input``'s ``on_frame``), so a bag is read once, and the frames land in
``DIR/frames/`` as `gpnav map` writes them. Frames mapped before are planned from their files.

Every frame is planned towards the same goal: in the world frame when the frame carries a pose
(so it moves in the map frame as the robot moves), else in the map frame, with the same seed, so
frame K's plan is the plan `gpnav plan --frame K` makes. Outputs, all atomic:

- ``DIR/plans/frame_NNNNNN.json``: the fields of ``plan.json`` (``gpnav.planning.document``) plus
  ``frame_index``, ``goal_map`` (the goal in this frame's map frame), ``path_length_m``,
  ``map_time_s`` and ``map_digest``; with ``figures`` also ``frame_NNNNNN.png``;
- ``DIR/plans/summary.json``: per frame the outcome (goal, subgoal, no traversable path, no
  map), cost, path length, tree size and times, the frames without a path, and the median and
  p95 of the plan and map times. (``DIR/summary.json`` is the map run's own summary.)

A rerun resumes: a frame whose plan was made with the same goal, seed and configuration on the
same map (``map_digest``) is not planned again, and when nothing changed nothing is rewritten.
A plan made with another goal, seed or configuration refuses the run (``ConfigError``) unless
``force``.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json
from gpnav.config import GpnavConfig, to_dict
from gpnav.errors import ConfigError, InputError
from gpnav.mapping.local_map import LAYERS, LocalMap
from gpnav.planning.document import goal_to_map, plan_document, plan_result_from_document
from gpnav.planning.rrt_star import STATUS_NONE, plan_path
from gpnav.runs.folder import RunFolder, newest_map_folder
from gpnav.runs.plans import npz_kind, write_plan

NO_MAP = "no map"


@dataclass
class FramePlan:
    """One row of ``plans/summary.json``: what planning frame ``frame_index`` gave."""

    frame_index: int
    outcome: str  # "goal" | "subgoal" | "no traversable path" | "no map"
    stamp_ns: int | None = None
    goal_frame: str | None = None  # "world" or "map"
    goal_map: list[float] | None = None  # the goal in this frame's map frame, m
    cost: float | None = None
    path_length_m: float | None = None
    tree_size: int | None = None
    plan_time_s: float | None = None
    map_time_s: float | None = None
    reason: str | None = None  # why there is no map


@dataclass
class SequenceRun:
    """What ``plan_frames`` did: per-frame rows, plans written and kept, where the files are."""

    out_dir: Path
    plans_dir: Path
    summary_path: Path
    frames: list[FramePlan]
    written: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    times_s: dict[str, dict[str, float]] = field(default_factory=dict)

    @property
    def no_path(self) -> list[int]:
        """Frames planned without a traversable path."""
        return [f.frame_index for f in self.frames if f.outcome == STATUS_NONE]

    @property
    def no_map(self) -> list[int]:
        """Selected frames that could not be mapped, so were not planned."""
        return [f.frame_index for f in self.frames if f.outcome == NO_MAP]

    @property
    def ok(self) -> bool:
        """True when every selected frame has a path to the goal or a sub-goal."""
        return not self.no_path and not self.no_map


def map_digest(local_map: LocalMap) -> str:
    """A digest of what a plan depends on in a map: the float32 layers, geometry and pose."""
    h = hashlib.sha256()
    for name in LAYERS:
        h.update(np.ascontiguousarray(local_map[name], dtype=np.float32).tobytes())
    g = local_map.geometry
    h.update(np.asarray([*g.origin_xy, g.resolution_m, *g.shape], dtype=np.float64).tobytes())
    pose = np.full(6, np.nan) if local_map.pose is None else local_map.pose
    h.update(np.asarray(pose, dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def path_length_m(waypoints: np.ndarray) -> float:
    """3D length of a polyline (K, 3), m; 0 for fewer than two points."""
    w = np.asarray(waypoints, dtype=float).reshape(-1, 3)
    return float(np.linalg.norm(np.diff(w, axis=0), axis=1).sum()) if len(w) > 1 else 0.0


def _stats(values: list[float]) -> dict[str, float]:
    return {
        "median_s": float(np.median(values)),
        "p95_s": float(np.percentile(values, 95)),
        "frames": len(values),
    }


def _read_doc(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(
            f"cannot resume over this plan; use --force ({type(exc).__name__})", path
        ) from exc
    if not isinstance(doc, dict):
        raise InputError("cannot resume over this plan (not a JSON object); use --force", path)
    return doc


class _Planner:
    """Plans one frame after another into ``folder``'s ``plans/``, keeping plans that are still
    valid."""

    def __init__(
        self,
        folder: RunFolder,
        goal_xy: tuple[float, float],
        cfg: GpnavConfig,
        seed: int | None,
        figures: bool,
        force: bool,
    ) -> None:
        self.folder = folder
        self.goal = [float(goal_xy[0]), float(goal_xy[1])]
        self.cfg = cfg
        self.config = json.loads(json.dumps(to_dict(cfg)))  # as a plan file holds it
        self.seed = int(cfg.planner.seed if seed is None else seed)
        self.figures = figures
        self.force = force
        self.rows: dict[int, FramePlan] = {}
        self.written: list[int] = []
        self.skipped: list[int] = []
        self._existing: dict[int, dict[str, Any]] = {}  # plan files read by check_resumable

    def check_resumable(self, indices: list[int]) -> None:
        """Refuse before any work when a selected frame was planned with another request."""
        if self.force:
            return
        for index in indices:
            path = self.folder.plans.path(index)
            if not path.is_file():
                continue
            doc = self._existing[index] = _read_doc(path)
            for key, want in (("goal", self.goal), ("seed", self.seed), ("config", self.config)):
                if doc.get(key) != want:
                    what = "configuration" if key == "config" else key
                    raise ConfigError(
                        f"{path}: planned with a different {what}; use --force to overwrite"
                    )

    def plan(self, local_map: LocalMap, source: str) -> FramePlan:
        """Plan frame ``local_map.frame_index`` (or keep its plan) and record its row."""
        index = int(local_map.frame_index)
        goal_frame = "world" if local_map.pose is not None else "map"
        goal_map = goal_to_map(tuple(self.goal), local_map, goal_frame)
        digest = map_digest(local_map)
        json_path, png = self.folder.plans.path(index), self.folder.plans.path(index, ".png")
        doc = None
        if json_path.is_file() and not self.force:
            doc = self._existing.pop(index, None) or _read_doc(json_path)
            if doc.get("map_digest") != digest:  # the map was made again since: plan again
                doc = None
        if doc is not None:
            if self.figures and not png.is_file():
                from gpnav.figures.plan_figure import write_plan_figure

                result = plan_result_from_document(doc, local_map)
                write_plan_figure(png, local_map, result, tuple(goal_map))
            self.skipped.append(index)
        else:
            result = plan_path(
                local_map, tuple(goal_map), self.cfg.planner, self.cfg.robot, seed=self.seed
            )
            extra = {
                "frame_index": index,
                "goal_map": [float(v) for v in goal_map],
                "path_length_m": path_length_m(result.waypoints),
                "map_time_s": local_map.timings_s.get("total"),
                "map_digest": digest,
            }
            doc = plan_document(
                result,
                local_map,
                tuple(self.goal),
                goal_frame,
                config=self.config,
                source=source,
                extra=extra,
            )
            figure = png if self.figures else None
            write_plan(json_path, doc, local_map, result, figure=figure, compact=True)
            doc = _read_doc(json_path)  # the row is what the file says, on every run alike
            self.written.append(index)
        row = FramePlan(
            frame_index=index,
            outcome=str(doc["status"]),
            stamp_ns=int(doc.get("stamp_ns", local_map.stamp_ns)),
            goal_frame=str(doc["frame"]),
            goal_map=doc.get("goal_map"),
            cost=doc.get("cost"),
            path_length_m=doc.get("path_length_m"),
            tree_size=doc.get("tree_size"),
            plan_time_s=doc.get("time_s"),
            map_time_s=doc.get("map_time_s"),
        )
        self.rows[index] = row
        return row


def _map_folder_failures(folder: RunFolder) -> dict[int, str]:
    """``frames_failed`` of a map folder's summary.json (index: reason); {} when unreadable."""
    try:
        failed = json.loads(folder.summary_path.read_text()).get("frames_failed") or {}
        return {int(k): str(v) for k, v in failed.items()}
    except (OSError, ValueError, AttributeError):
        return {}


def plan_frames(
    path: str | Path | None,
    goal_xy: tuple[float, float],
    cfg: GpnavConfig,
    frames: slice | range | None = None,
    out_dir: str | Path | None = None,
    seed: int | None = None,
    figures: bool = False,
    force: bool = False,
    topic: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SequenceRun:
    """Plan every selected frame of ``path`` (see the module docstring) towards ``goal_xy``.

    ``frames`` selects by frame index, with Python slice rules (default: all). For a map folder
    ``out_dir`` defaults to the folder itself; a scan input needs ``out_dir``, the map folder
    it is mapped into. ``progress(done, total)`` is called after each frame.
    """
    path = newest_map_folder().path if path is None else Path(path)
    if not path.exists():
        raise InputError("no such file or folder", path)
    if frames is None:
        frames = slice(None)
    elif isinstance(frames, range):
        frames = slice(frames.start, frames.stop, frames.step)
    seed = int(cfg.planner.seed if seed is None else seed)
    if RunFolder(path).is_map:
        return _plan_map_folder(
            RunFolder(path), goal_xy, cfg, frames, out_dir, seed, figures, force, progress
        )
    if path.is_file() and path.suffix.lower() == ".npz":
        if npz_kind(path) != "scan":
            raise InputError("--frames needs a map folder or a scan input, not one map file", path)
    if out_dir is None:
        raise InputError("a scan input needs an output (map) folder", path)
    return _plan_scan_input(
        path, goal_xy, cfg, frames, RunFolder(out_dir), seed, figures, force, topic, progress
    )


def _plan_map_folder(
    folder: RunFolder,
    goal_xy: tuple[float, float],
    cfg: GpnavConfig,
    frames: slice,
    out_dir: str | Path | None,
    seed: int,
    figures: bool,
    force: bool,
    progress: Callable[[int, int], None] | None,
) -> SequenceRun:
    files = folder.frames.by_index()
    present = sorted(files)
    if not present:
        raise InputError("map folder holds no frames/frame_*.npz", folder.path)
    selection = range(*frames.indices(present[-1] + 1))
    have = set(present)
    failures = {k: v for k, v in _map_folder_failures(folder).items() if k in selection}
    indices = [i for i in selection if i in have]
    if not indices:
        raise InputError(
            f"no map frame in the selection (frames {present[0]}-{present[-1]})", folder.path
        )
    out = RunFolder(out_dir) if out_dir is not None else folder
    planner = _Planner(out, goal_xy, cfg, seed, figures, force)
    planner.check_resumable(indices)
    total = len(indices) + len(failures)
    for done, index in enumerate(indices, start=1):
        file = files[index]
        planner.plan(LocalMap.load(file), str(file))
        if progress is not None:
            progress(done, total)
    for index, reason in failures.items():
        planner.rows[index] = FramePlan(index, NO_MAP, reason=reason)
    return _finish(planner, folder, str(folder.path), selection, progress, total)


def _plan_scan_input(
    path: Path,
    goal_xy: tuple[float, float],
    cfg: GpnavConfig,
    frames: slice,
    out: RunFolder,
    seed: int,
    figures: bool,
    force: bool,
    topic: str | None,
    progress: Callable[[int, int], None] | None,
) -> SequenceRun:
    from gpnav.ingest.sources import open_source
    from gpnav.runs.map_run import map_input

    count = open_source(path, topic=topic).count
    selection = range(*frames.indices(count))
    if len(selection) == 0:
        raise InputError(f"no frames selected (the input holds {count})", path)
    planner = _Planner(out, goal_xy, cfg, seed, figures, force)
    planner.check_resumable(list(selection))
    total = len(selection)

    def on_frame(local_map: LocalMap) -> None:
        index = int(local_map.frame_index)
        planner.plan(local_map, str(out.frames.path(index)))
        if progress is not None:
            progress(len(planner.rows), total)

    mapped = map_input(
        path,
        out.path,
        cfg,
        topic=topic,
        frames=frames,
        figures=figures,
        force=force,
        on_frame=on_frame,
    )
    for index in mapped.skipped:  # mapped by an earlier run: plan from the file
        file = out.frames.path(index)
        planner.plan(LocalMap.load(file), str(file))
        if progress is not None:
            progress(len(planner.rows), total)
    for index, reason in mapped.failed.items():
        planner.rows[index] = FramePlan(index, NO_MAP, reason=reason)
    return _finish(planner, out, str(path), selection, progress, total)


def _finish(
    planner: _Planner,
    map_dir: RunFolder,
    input_name: str,
    selection: range,
    progress: Callable[[int, int], None] | None,
    total: int,
) -> SequenceRun:
    """Write ``plans/summary.json`` (only when its content changed) and return the run."""
    rows = [planner.rows[k] for k in sorted(planner.rows)]
    plan_times = [r.plan_time_s for r in rows if r.plan_time_s is not None]
    map_times = [r.map_time_s for r in rows if r.map_time_s is not None]
    both = [
        r.plan_time_s + r.map_time_s
        for r in rows
        if r.plan_time_s is not None and r.map_time_s is not None
    ]
    times = {
        name: _stats(values)
        for name, values in (("plan", plan_times), ("map", map_times), ("map_plus_plan", both))
        if values
    }
    outcomes: dict[str, int] = {}
    for r in rows:
        outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
    summary = {
        "gpnav_version": __version__,
        "input": input_name,
        "map_dir": str(map_dir.path),
        "goal": planner.goal,
        "seed": planner.seed,
        "frames_selected": [selection.start, selection.stop, selection.step],
        "frame_count": len(rows),
        "outcomes": outcomes,
        "frames_no_path": [r.frame_index for r in rows if r.outcome == STATUS_NONE],
        "frames_no_map": {str(r.frame_index): r.reason for r in rows if r.outcome == NO_MAP},
        "times_s": times,
        "frames": [asdict(r) for r in rows],
        "config": planner.config,
    }
    folder = planner.folder
    summary_path = folder.plans_summary_path
    if _changed(summary_path, summary):
        write_json(summary_path, summary)
    if progress is not None:
        progress(total, total)
    return SequenceRun(
        folder.path, folder.plans.dir, summary_path, rows, planner.written, planner.skipped, times
    )


def _changed(path: Path, obj: dict[str, Any]) -> bool:
    """False when ``path`` already holds exactly ``obj`` (so a rerun rewrites nothing)."""
    try:
        return json.loads(path.read_text()) != json.loads(json.dumps(obj))
    except (OSError, ValueError):
        return True
