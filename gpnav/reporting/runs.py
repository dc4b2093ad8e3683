"""Run folders written by ``gpnav map``, ``gpnav plan`` and ``gpnav trial``, read for reports.

A folder is recognised by what it holds (``gpnav.runs.folder``): a trial run (``trials.csv``,
optional ``summary.json`` and ``trajectories/``), a map run (``summary.json`` beside
``frames/``, and after `gpnav plan --frames` its per-frame plans) or a plan run (``plan.json``).
Anything else is no gpnav run and raises ``InputError``. Reading is tolerant of missing optional
parts (a trial folder without trajectories still gives its table rows); what a figure needs and a
folder lacks is left to the report to name.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import read_json_object
from gpnav.errors import InputError
from gpnav.npzfile import load_npz
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv

DEFAULT_METHOD = "gp-rrt"
DEFAULT_LOCALIZATION = "gt"
TRUE_WORDS = {"true", "1", "yes", "y", "t"}
FALSE_WORDS = {"false", "0", "no", "n", "f", ""}


@dataclass
class TrialRun:
    """A ``gpnav trial`` folder: ``rows`` are trials.csv with numbers parsed (text stays text)."""

    path: Path
    rows: list[dict[str, Any]]
    summary: dict[str, Any]
    trajectory_paths: dict[int, Path]
    _trajectories: dict[int, dict[str, np.ndarray]] = field(default_factory=dict, repr=False)

    @property
    def env(self) -> str:
        return str(self.summary.get("env") or "?")

    @property
    def task(self) -> str:
        return str(self.summary.get("task") or self.path.name)

    def method_of(self, row: dict[str, Any]) -> str:
        """The row's method column, else the summary's, else gp-rrt."""
        return str(row.get("method") or self.summary.get("method") or DEFAULT_METHOD)

    def localization_of(self, row: dict[str, Any]) -> str:
        return str(
            row.get("localization") or self.summary.get("localization") or DEFAULT_LOCALIZATION
        )

    def trajectory(self, trial: int) -> dict[str, np.ndarray] | None:
        """Arrays of ``trajectories/trial_NNN.npz`` (t, x, y, z, roll, pitch, yaw, v, w ...)."""
        path = self.trajectory_paths.get(trial)
        if path is None:
            return None
        if trial not in self._trajectories:
            self._trajectories[trial] = load_npz(path)
        return self._trajectories[trial]


@dataclass
class MapRun:
    """A ``gpnav map`` folder: its summary, its frame files in frame order and its per-frame
    plans (``plans/frame_NNNNNN.json``, with ``plans/summary.json``) when it has them."""

    path: Path
    summary: dict[str, Any]
    frame_paths: list[Path]
    plan_paths: list[Path] = field(default_factory=list)
    plan_summary: dict[str, Any] | None = None


@dataclass
class PlanRun:
    """A ``gpnav plan`` folder: the contents of ``plan.json``."""

    path: Path
    plan: dict[str, Any]


@dataclass
class RunSet:
    """Every run a report is built from, by kind."""

    trials: list[TrialRun] = field(default_factory=list)
    maps: list[MapRun] = field(default_factory=list)
    plans: list[PlanRun] = field(default_factory=list)


def as_bool(value: Any) -> bool:
    """True/False from a parsed success cell (bool, 0/1, 'yes'...)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, int | float):
        return bool(value) and not (isinstance(value, float) and math.isnan(value))
    return str(value).strip().lower() in TRUE_WORDS


def load_run(path: str | Path) -> TrialRun | MapRun | PlanRun:
    """The run held by folder ``path``; ``InputError`` when it is no gpnav run."""
    path = Path(path)
    if not path.is_dir():
        raise InputError("no such run folder", path)
    folder = RunFolder(path)
    kind = folder.kind()
    if kind == "trial":
        summary = folder.summary() if folder.summary_path.is_file() else {}
        rows = read_trials_csv(folder.trials_csv)
        return TrialRun(path, rows, summary, folder.trajectories())
    if kind == "map":
        plans = folder.plans_summary_path
        return MapRun(
            path,
            folder.summary(),
            folder.frames.files(),
            folder.plans.files(),
            read_json_object(plans) if plans.is_file() else None,
        )
    if kind == "plan":
        return PlanRun(path, read_json_object(folder.plan_json))
    raise InputError(
        "not a gpnav run folder (no trials.csv, plan.json, or summary.json with frames/)", path
    )


def is_run_folder(path: Path) -> bool:
    """True when ``path`` looks like a folder ``load_run`` reads."""
    return RunFolder(path).kind() is not None


def discover_runs(root: str | Path) -> list[Path]:
    """Run folders directly under ``root`` (e.g. ``reports/``), in name order."""
    root = Path(root)
    if not root.is_dir():
        return []
    return [p for p in sorted(root.iterdir()) if is_run_folder(p)]


def load_runs(paths: list[Path]) -> RunSet:
    """Load and sort ``paths`` into a ``RunSet``; the first folder that is no run raises."""
    runs = RunSet()
    for p in paths:
        run = load_run(p)
        if isinstance(run, TrialRun):
            runs.trials.append(run)
        elif isinstance(run, MapRun):
            runs.maps.append(run)
        else:
            runs.plans.append(run)
    return runs
