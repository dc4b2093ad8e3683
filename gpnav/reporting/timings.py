"""Stage times gathered from run folders, for the stage-time distribution figure.

Trial samples are grouped by method. Per call (ms): a map run's frame files (each
``frame_NNNNNN.npz`` records the seconds of its stages under ``timings``), or, where frames carry
none, the median and p95 in its ``summary.json`` (``stage_times_s``), which then stand in as two
points and the report says so; and a trial run's ``<stage>_time_median_s`` columns (the median
call of that trial, one value a trial).
Per trial (s): a trial run's totals, ``<stage>_time_total_s`` and ``<stage>_time_s`` columns (e.g.
physics, sensing; not the trial's own ``time_s`` nor its ``wall_time_s``).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gpnav.reporting.runs import MapRun, RunSet


def frame_timings_s(path: Path) -> dict[str, float]:
    """The ``timings`` (s per stage) a frame file records; empty when it has none."""
    try:
        with np.load(path, allow_pickle=False) as npz:
            if "timings" not in npz.files:
                return {}
            data = json.loads(str(npz["timings"]))
    except (OSError, ValueError):
        return {}
    return {
        k: float(v)
        for k, v in data.items()
        if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)
    }


def _map_samples(run: MapRun) -> tuple[dict[str, list[float]], list[str]]:
    samples: dict[str, list[float]] = {}
    for path in run.frame_paths:
        for stage, seconds in frame_timings_s(path).items():
            samples.setdefault(stage, []).append(1000.0 * seconds)
    if samples:
        return samples, []
    stats = run.summary.get("stage_times_s")
    if not isinstance(stats, dict) or not stats:
        return {}, [f"{run.path.name}: no stage times in its frames or summary.json"]
    for stage, entry in stats.items():
        if isinstance(entry, dict):
            values = [entry.get("median_s"), entry.get("p95_s")]
            samples[stage] = [1000.0 * v for v in values if isinstance(v, int | float)]
    return samples, [f"{run.path.name}: frames carry no timings; summary median and p95 drawn"]


@dataclass
class StageTimes:
    """Samples of each stage's time: per call in ms, per trial (totals) in s."""

    per_call_ms: dict[str, np.ndarray] = field(default_factory=dict)
    per_trial_s: dict[str, np.ndarray] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)


def _trial_column(col: str) -> tuple[str, str] | None:
    """('call' | 'total', stage) for a timing column of trials.csv, else None."""
    if col in ("time_s", "wall_time_s") or not col.endswith("_s") or "_time" not in col:
        return None
    stage, _, rest = col.partition("_time")
    if rest == "_median_s":
        return "call", stage
    if rest in ("_total_s", "_s"):
        return "total", stage
    return None


def stage_times(runs: RunSet) -> StageTimes:
    """Every stage's time samples gathered from ``runs`` (see the module docstring)."""
    out = StageTimes()
    per_call: dict[str, list[float]] = {}
    per_trial: dict[str, list[float]] = {}
    for run in runs.maps:
        map_samples, map_notes = _map_samples(run)
        out.notes += map_notes
        for stage, values in map_samples.items():
            per_call.setdefault(f"map run: {stage}", []).extend(values)
    for run in runs.trials:
        for row in run.rows:
            method = run.method_of(row)
            for col, value in row.items():
                kind = _trial_column(col)
                if kind is None or isinstance(value, bool) or not isinstance(value, int | float):
                    continue
                if not math.isfinite(value):
                    continue
                if kind[0] == "call":
                    key = f"{method}: {kind[1]} (median)"
                    per_call.setdefault(key, []).append(1000.0 * value)
                else:
                    per_trial.setdefault(f"{method}: {kind[1]}", []).append(float(value))
    out.per_call_ms = {k: np.asarray(v) for k, v in per_call.items()}
    out.per_trial_s = {k: np.asarray(v) for k, v in per_trial.items()}
    return out
