"""The map run over a whole input (`gpnav map`): every selected frame through the map step
(``gpnav.mapping.pipeline.map_scan``) into a map folder (``gpnav.runs.folder``), resumable.

A frame is done when every file the run asks for exists; a rerun skips done frames (after checking
that they were mapped with the same map configuration) and replays the frames before the first
missing one, so that a resumed run maps exactly as an uninterrupted one. With a true terrain each
frame is scored as it is written (``gpnav.runs.truth``) and the scores go into the summary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import remove_temporaries, write_json
from gpnav.config import GpnavConfig, to_dict
from gpnav.errors import ConfigError, FitError, GpnavError, InputError
from gpnav.ingest.scan import Scan
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.memory import PointMemory
from gpnav.mapping.pipeline import STAGES, grid_geometry, map_scan
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.runs.folder import RunFolder
from gpnav.traversability.features import MAP_ROBOT_KEYS

if TYPE_CHECKING:
    from gpnav.runs.truth import FrameScores
    from gpnav.simulation.terrain import Terrain


@dataclass
class MapRunResult:
    """What ``map_input`` did: frames written, skipped (already there), failed (index: reason);
    ``truth`` the summary's scores against the true terrain when one was given."""

    out_dir: Path
    summary_path: Path
    frame_count: int
    written: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: dict[int, str] = field(default_factory=dict)
    timings_s: dict[str, dict[str, float]] = field(default_factory=dict)
    truth: dict[str, Any] | None = None


def _stage_stats(per_frame: list[dict[str, float]]) -> dict[str, dict[str, float]]:
    stats = {}
    for stage in STAGES:
        values = [t[stage] for t in per_frame if stage in t]
        if values:
            stats[stage] = {
                "median_s": float(np.median(values)),
                "p95_s": float(np.percentile(values, 95)),
                "frames": len(values),
            }
    return stats


def map_config(config: dict[str, Any]) -> dict[str, Any]:
    """The part of a configuration (as ``to_dict`` gives it) that shapes a map: preprocess, grid,
    sgp and the robot's ``MAP_ROBOT_KEYS``. Planner, controller, trial and the rest do not."""
    robot = config.get("robot", {})
    return {
        "preprocess": config.get("preprocess"),
        "grid": config.get("grid"),
        "sgp": config.get("sgp"),
        "robot": {k: robot.get(k) for k in MAP_ROBOT_KEYS},
    }


def _check_resumable(existing: Path, cfg: GpnavConfig) -> dict[str, float]:
    """Timings of a frame written earlier; ConfigError if it was mapped with a configuration
    whose map part (``map_config``) differs."""
    try:
        previous = LocalMap.load(existing)
    except InputError as exc:
        raise InputError(f"cannot resume over this frame; use --force ({exc})") from exc
    if previous.config and map_config(previous.config) != map_config(to_dict(cfg)):
        raise ConfigError(
            f"{existing}: mapped with a different configuration; use --force to overwrite"
        )
    return previous.timings_s


def map_input(
    path: str | Path,
    out_dir: str | Path,
    cfg: GpnavConfig,
    topic: str | None = None,
    frames: range | slice | None = None,
    figures: bool = True,
    force: bool = False,
    progress: Callable[[int, int], None] | None = None,
    on_frame: Callable[[LocalMap], None] | None = None,
    terrain: Terrain | None = None,
    terrain_source: str | None = None,
) -> MapRunResult:
    """Map every selected frame of the input at ``path`` into ``out_dir``.

    Writes ``frames/frame_NNNNNN.npz`` (and ``.png`` panels with ``figures``) and
    ``summary.json``. A frame is done when every file the run asks for exists: done frames are
    skipped unless ``force``, and a frame whose panel a killed run never wrote gets it from its
    saved map; temporaries a killed run left behind are removed. A frame that cannot be mapped
    (no finite point, too few to fit) is recorded in the summary and the run goes on;
    ``InputError`` when no frame at all could be mapped, or when the input breaks mid-way
    (after the summary of what was done is written). ``progress(done, total)`` is called after
    each frame; ``on_frame(local_map)`` after each frame written, with the map as its file holds
    it (``LocalMap.as_saved``; e.g. to plan on it while the input is read: ``gpnav plan
    --frames``).

    With ``terrain`` (the true surface, named ``terrain_source`` in the summary) every posed
    frame of the folder is scored (``gpnav.runs.truth``) into the summary under ``truth``, and
    into ``MapRunResult.truth``, which stays None when no frame has a pose.
    """
    from gpnav.ingest.sources import open_source

    folder = RunFolder(out_dir)
    source = open_source(path, topic=topic)
    selection = _selection(source.count, frames, path)
    for tmp_dir in (folder.path, folder.frames.dir):
        remove_temporaries(tmp_dir)
    scores = None
    if terrain is not None:
        from gpnav.runs.truth import FrameScores

        scores = FrameScores(terrain, terrain_source)
    run = _Run(folder, cfg, figures, selection, progress, on_frame, scores)
    run.result = MapRunResult(folder.path, folder.summary_path, len(selection))
    todo = _resume(run, force)
    read_error = _map_frames(run, source, todo) if todo else None
    result = run.result
    nothing = bool(result.failed) and not result.written and not result.skipped
    if scores is not None and read_error is None and not nothing:
        result.truth = scores.entry(folder)
    _write_summary(run, path, source, topic, read_error)
    if read_error is not None:
        raise read_error
    if nothing:
        first = min(result.failed)
        raise InputError(f"no frame could be mapped (frame {first}: {result.failed[first]})", path)
    return result


@dataclass
class _Run:
    """What the steps of one ``map_input`` share."""

    folder: RunFolder
    cfg: GpnavConfig
    figures: bool
    selection: range
    progress: Callable[[int, int], None] | None
    on_frame: Callable[[LocalMap], None] | None = None
    scores: FrameScores | None = None
    result: MapRunResult = field(init=False)
    per_frame: list[dict[str, float]] = field(default_factory=list)  # stage times of each frame
    done: int = 0

    def step(self) -> None:
        if self.progress is not None:
            self.progress(self.done, len(self.selection))


def _selection(count: int, frames: range | slice | None, path: str | Path) -> range:
    """The frame indices ``frames`` selects of an input of ``count`` frames (clipped to it)."""
    if frames is None:
        frames = slice(None)
    elif isinstance(frames, range):
        frames = slice(frames.start, frames.stop, frames.step)
    selection = range(*frames.indices(count))
    if len(selection) == 0:
        raise InputError(f"no frames selected (the input holds {count})", path)
    return selection


def _resume(run: _Run, force: bool) -> list[int]:
    """The frames still to map. A frame mapped earlier (same configuration) is skipped; when the
    run wants panels and its panel is missing, the panel is drawn from the saved map."""
    todo = []
    for index in run.selection:
        npz = run.folder.frames.path(index)
        if force or not npz.is_file():
            todo.append(index)
            continue
        run.per_frame.append(_check_resumable(npz, run.cfg))
        png = run.folder.frames.path(index, ".png")
        if run.figures and not png.is_file():
            _write_panel(LocalMap.load(npz), png)
        run.result.skipped.append(index)
    run.done = len(run.result.skipped)
    run.step()
    return todo


def _map_frames(run: _Run, source: Any, todo: list[int]) -> InputError | None:
    """Map the ``todo`` frames in input order; the error of an input that breaks mid-way."""
    cfg, selection, result = run.cfg, run.selection, run.result
    model = SGPElevationMap(cfg.sgp)
    memory = PointMemory(cfg.preprocess.memory_scans) if cfg.preprocess.memory_scans else None
    # Frames already mapped are replayed (warm start, memory) so that a resumed run maps
    # exactly as an uninterrupted one; with a memory that starts a few frames earlier.
    first = max(selection.start, todo[0] - selection.step)
    if memory is not None:
        reach = max(cfg.preprocess.memory_scans, memory.drop_scans)
        first = max(selection.start, first - reach * selection.step)
    todo_set = set(todo)
    try:
        for scan in source.scans(range(first, todo[-1] + 1)):
            if scan.index not in todo_set:
                if scan.index in selection:
                    _replay(scan, run.folder, cfg, model, memory)
                continue
            try:
                local_map = map_scan(scan, cfg, model, memory)
            except (FitError, InputError) as exc:  # this frame only: no points, no fit
                result.failed[scan.index] = str(exc)
                model.reset()
            else:
                _save_frame(run, local_map, scan.index)
            run.done += 1
            run.step()
    except InputError as exc:  # the input itself broke (a corrupt message): keep what is done
        return exc
    return None


def _save_frame(run: _Run, local_map: LocalMap, index: int) -> None:
    """The frame's map, then its panel: a frame is done once its last file is in place."""
    local_map.save(run.folder.frames.path(index))
    if run.figures:
        _write_panel(local_map, run.folder.frames.path(index, ".png"))
    saved = local_map.as_saved()  # what a resumed run would read back: scored and planned on
    if run.scores is not None:
        run.scores.add(index, saved)
    run.per_frame.append(local_map.timings_s)
    run.result.written.append(index)
    if run.on_frame is not None:
        run.on_frame(saved)


def _write_summary(
    run: _Run, path: str | Path, source: Any, topic: str | None, read_error: InputError | None
) -> None:
    result, selection = run.result, run.selection
    result.timings_s = _stage_stats(run.per_frame)
    summary = {
        "gpnav_version": __version__,
        "input": str(path),
        "input_description": _describe(source),
        "attitude_source": source.attitude_source,
        "topic": topic,
        "frames_selected": [selection.start, selection.stop, selection.step],
        "frame_count": len(result.written) + len(result.skipped),
        "frames_written": result.written,
        "frames_skipped": result.skipped,
        "frames_failed": {str(k): v for k, v in result.failed.items()},
        "stage_times_s": result.timings_s,
        "config": to_dict(run.cfg),
        "error": None if read_error is None else str(read_error),
    }
    if result.truth is not None:
        summary["truth"] = result.truth
    write_json(result.summary_path, summary)


def _replay(
    scan: Scan,
    folder: RunFolder,
    cfg: GpnavConfig,
    model: SGPElevationMap,
    memory: PointMemory | None,
) -> None:
    """Bring the model and the memory to where mapping this (already mapped) frame left them."""
    from gpnav.ingest.preprocess import preprocess

    existing = folder.frames.path(scan.index)
    previous = LocalMap.load(existing) if existing.is_file() else None
    if previous is not None:
        model.warm_start(previous.hyperparameters)
    else:  # it failed before, and a failed frame resets the warm start
        model.reset()
    if memory is not None and scan.pose is not None:
        try:
            points = preprocess(scan, cfg.preprocess, cfg.grid)
        except InputError:
            return
        memory.merge(points, scan.pose, grid_geometry(cfg))
        if previous is not None and "drop" in previous.layers:
            memory.remember_drops(previous["drop"] > 0, scan.pose, previous.geometry)


def _describe(source: Any) -> dict[str, Any]:
    try:
        return source.describe()
    except GpnavError as exc:
        return {"error": str(exc)}


def _write_panel(local_map: LocalMap, path: Path) -> None:
    from gpnav.atomic import write_with
    from gpnav.figures.map_panels import map_panel_figure

    figure = map_panel_figure(local_map)
    write_with(path, lambda tmp: figure.savefig(tmp, format="png", dpi=90))
