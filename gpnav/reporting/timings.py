"""Stage times gathered from run folders, in ms, for the stage-time distribution figure.

Sources: a map run's frame files (each ``frame_NNNNNN.npz`` records the seconds of its stages under
``timings``), or, where frames carry none, the median and p95 in its ``summary.json``
(``stage_times_s``), which then stand in as two points and the report says so; and a trial run's
``trials.csv`` columns named ``*_time_s`` or ``*_time_ms`` other than the trial's own ``time_s``
(one value a trial: e.g. its total or median map and plan time).
"""

from __future__ import annotations

import json
import math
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


def stage_samples_ms(runs: RunSet) -> tuple[dict[str, np.ndarray], list[str]]:
    """Every stage's time samples in ms, by stage name, and notes on what stood in for what."""
    samples: dict[str, list[float]] = {}
    notes: list[str] = []
    for run in runs.maps:
        map_samples, map_notes = _map_samples(run)
        notes += map_notes
        for stage, values in map_samples.items():
            samples.setdefault(f"map: {stage}", []).extend(values)
    for run in runs.trials:
        for row in run.rows:
            for col, value in row.items():
                if col == "time_s" or not col.endswith(("_time_s", "_time_ms")):
                    continue
                if isinstance(value, bool) or not isinstance(value, int | float):
                    continue
                if math.isfinite(value):
                    ms = float(value) * (1.0 if col.endswith("_ms") else 1000.0)
                    name = col.removesuffix("_ms").removesuffix("_s").replace("_", " ")
                    samples.setdefault(f"trial: {name}", []).append(ms)
    return {k: np.asarray(v) for k, v in samples.items()}, notes
