"""The layout of gpnav's run folders, in one place: which file each command writes where, how a
folder's kind is told from what it holds, and the small reads its readers share.

- map run (`gpnav map`): ``summary.json`` beside ``frames/frame_NNNNNN.npz`` (and ``.png``
  panels); after `gpnav plan --frames` also ``plans/frame_NNNNNN.json`` (and ``.png``) with
  ``plans/summary.json``; `gpnav mosaic` writes into ``mosaic/`` by default;
- plan run (`gpnav plan`): ``plan.json`` and ``plan.png``;
- mosaic (`gpnav mosaic`): ``mosaic.npz`` and ``mosaic.png``;
- trial run (`gpnav trial`): ``trials.csv``, ``summary.json``, ``trajectories/trial_NNN.npz``
  and, when recorded, ``bags/trial_NNN/``;
- sweep (`gpnav sweep`): ``sweep.csv`` beside one trial folder a combination.

A folder is a trial run when it holds ``trials.csv``, else a map run when it holds
``summary.json`` and ``frames/``, else a plan run when it holds ``plan.json``.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpnav.atomic import read_json_object
from gpnav.errors import InputError

REPORTS = Path("reports")  # where the commands put their folders by default

FRAMES = "frames"
PLANS = "plans"
TRAJECTORIES = "trajectories"
BAGS = "bags"
MOSAIC = "mosaic"
SUMMARY = "summary.json"
PLAN = "plan"
TRIALS_CSV = "trials.csv"
SWEEP_CSV = "sweep.csv"


def frame_name(index: int, suffix: str = ".npz") -> str:
    """``frame_NNNNNN<suffix>``: the file name of frame ``index`` (its map or its plan)."""
    return f"frame_{index:06d}{suffix}"


def trial_name(trial: int) -> str:
    """``trial_NNN``: the name of trial ``trial``'s trajectory, bag and frame ids."""
    return f"trial_{trial:03d}"


def _numbered(files: list[Path], prefix: str) -> dict[int, Path]:
    """``prefix_<digits>`` files by their number, in the order given; other names are left out."""
    out = {}
    for f in files:
        match = re.fullmatch(rf"{prefix}_(\d+)", f.stem)
        if match:
            out[int(match.group(1))] = f
    return out


@dataclass(frozen=True)
class FrameFiles:
    """A folder of one file a frame, ``frame_NNNNNN<suffix>``: a map run's ``frames/`` or
    ``plans/``."""

    dir: Path
    suffix: str

    def path(self, index: int, suffix: str | None = None) -> Path:
        """``frame_NNNNNN<suffix>`` of frame ``index`` (by default the folder's own suffix)."""
        return self.dir / frame_name(index, suffix or self.suffix)

    def files(self) -> list[Path]:
        """The frame files (``frame_*<suffix>``) in name order, so frame order."""
        return sorted(self.dir.glob(f"frame_*{self.suffix}"))

    def by_index(self) -> dict[int, Path]:
        """The frame files by frame index, in frame order."""
        return _numbered(self.files(), "frame")


class RunFolder:
    """One run folder at ``path`` (module docstring): its files by name, and what it holds."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        # map runs: the frames, the summary (a trial run's too), the per-frame plans
        self.frames = FrameFiles(self.path / FRAMES, ".npz")
        self.summary_path = self.path / SUMMARY
        self.plans = FrameFiles(self.path / PLANS, ".json")
        self.plans_summary_path = self.plans.dir / SUMMARY
        # plan runs
        self.plan_json = self.path / f"{PLAN}.json"
        self.plan_png = self.path / f"{PLAN}.png"
        # where `gpnav mosaic` writes a map run's mosaic by default; a mosaic folder's files
        self.mosaic_dir = self.path / MOSAIC
        self.mosaic_npz = self.path / f"{MOSAIC}.npz"
        self.mosaic_png = self.path / f"{MOSAIC}.png"
        # trial runs and sweeps
        self.trials_csv = self.path / TRIALS_CSV
        self.sweep_csv = self.path / SWEEP_CSV

    def __repr__(self) -> str:
        return f"RunFolder({str(self.path)!r})"

    def summary(self) -> dict[str, Any]:
        """The contents of ``summary.json``; ``InputError`` when it is missing or no object."""
        return read_json_object(self.summary_path)

    @property
    def is_map(self) -> bool:
        """True for a folder of `gpnav map` (``frames/`` beside ``summary.json``)."""
        return self.frames.dir.is_dir() and self.summary_path.is_file()

    @property
    def is_sweep(self) -> bool:
        return self.sweep_csv.is_file()

    # a trial run's files by trial
    def trajectory_path(self, trial: int) -> Path:
        """``trajectories/trial_NNN.npz``: trial ``trial``'s trajectory and plans."""
        return self.path / TRAJECTORIES / f"{trial_name(trial)}.npz"

    def trajectories(self) -> dict[int, Path]:
        """The trajectory files by trial, in trial order."""
        return _numbered(sorted((self.path / TRAJECTORIES).glob("trial_*.npz")), "trial")

    def bag_path(self, trial: int) -> Path:
        """``bags/trial_NNN``: the bag of trial ``trial``'s scans (``record``)."""
        return self.path / BAGS / trial_name(trial)

    def kind(self) -> str | None:
        """'trial', 'map' or 'plan' (module docstring), None for any other folder."""
        if not self.path.is_dir():
            return None
        if self.trials_csv.is_file():
            return "trial"
        if self.is_map:
            return "map"
        if self.plan_json.is_file():
            return "plan"
        return None


def newest_map_folder(reports: Path = REPORTS) -> RunFolder:
    """The map folder under ``reports`` whose summary.json was written last."""
    folders = [RunFolder(p) for p in reports.glob("*") if p.is_dir()]
    folders = [f for f in folders if f.is_map]
    if not folders:
        raise InputError("no map folder (with frames/ and summary.json) found; give INPUT", reports)
    return max(folders, key=lambda f: (f.summary_path.stat().st_mtime_ns, f.path.name))
