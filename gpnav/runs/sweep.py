"""A sweep's run (`gpnav sweep`): every combination of a checked sweep
(``gpnav.evaluation.sweep``) as an ordinary trial folder, and the sweep's table.

The combination (task, method, values) runs into ``DIR/<task>-<method>[-<localisation>]/<key>=
<value>_...``; ``DIR/sweep.csv`` has a row a combination (``SWEEP_COLUMNS`` after one column per
grid key), rewritten as each finishes. A rerun skips complete combinations and finishes the
others' missing trials.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpnav.evaluation.backends import Backend
from gpnav.evaluation.sweep import SWEEP_COLUMNS, Combination, Sweep
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv, write_csv
from gpnav.runs.trials import run_trials


def combination_folder(root: Path, combo: Combination) -> RunFolder:
    """``root/<task>-<method>[-<localisation>]/<key>=<value>_...``."""
    suffix = "" if combo.localization == "gt" else f"-{combo.localization}"
    name = "_".join(f"{k}={_fmt(v)}" for k, v in combo.values.items()) or "defaults"
    return RunFolder(root / f"{combo.task}-{combo.method}{suffix}" / name)


def _fmt(value: Any) -> str:
    return str(value).replace("/", "-").replace(" ", "")


def sweep_row(combo: Combination, summary: dict[str, Any], wall_s: float) -> dict[str, Any]:
    """The sweep.csv row of a finished combination, from its summary.json."""
    m = summary.get("metrics_success") or {}

    def mean(key: str) -> float:
        v = m.get(key)
        return math.nan if not v or not v.get("n") else float(v["mean"])

    ratio = summary.get("path_length_over_oracle") or {}
    return {
        **combo.values,
        "task": combo.task,
        "method": combo.method,
        "localization": combo.localization,
        "trials": int(summary.get("trials", 0)),
        "success_rate": float(summary.get("success_rate", math.nan)),
        "path_length_mean": mean("path_length"),
        "length_over_oracle": float(ratio["mean"]) if ratio.get("n") else math.nan,
        "v_avg": mean("v_avg"),
        "max_roll": mean("max_roll"),
        "max_pitch": mean("max_pitch"),
        "wall_time_s": wall_s,
    }


def _finished(folder: RunFolder, n: int) -> dict[str, Any] | None:
    """The summary of a combination whose n trials are all written, else None."""
    try:
        summary = json.loads(folder.summary_path.read_text())
    except (OSError, ValueError):
        return None
    if summary.get("status") != "complete" or summary.get("trials") != n:
        return None
    rows = read_trials_csv(folder.trials_csv)
    if sorted(int(r["trial"]) for r in rows) != list(range(n)):
        return None
    if not all(folder.trajectory_path(i).is_file() for i in range(n)):
        return None
    return summary


def _wall_s(folder: RunFolder) -> float:
    rows = read_trials_csv(folder.trials_csv)
    return float(sum(float(r.get("wall_time_s", 0.0)) for r in rows))


@dataclass
class SweepResult:
    out_dir: Path
    csv: Path
    rows: list[dict[str, Any]]
    ran: int  # trials run now
    kept: int  # combinations already complete


def run_sweep(
    sweep: Sweep,
    out_dir: str | Path,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> SweepResult:
    """Run every combination of ``sweep`` into ``out_dir`` on ``backend``; ``progress(done,
    total)`` counts trials over the whole sweep."""
    out = RunFolder(out_dir)
    combos = sweep.combinations()
    scenarios = [sweep.scenario(c) for c in combos]
    total = len(combos) * sweep.n
    rows: list[dict[str, Any]] = []
    done = ran = kept = 0
    csv_path = out.sweep_csv
    for combo, scenario in zip(combos, scenarios, strict=True):
        folder = combination_folder(out.path, combo)
        summary = _finished(folder, sweep.n)
        if summary is not None:
            kept += 1
        else:
            base = done

            def step(finished: int, _n: int, base: int = base) -> None:
                if progress is not None:
                    progress(base + finished, total)

            run = run_trials(
                scenario,
                sweep.n,
                folder.path,
                sweep.seed,
                combo.method,
                backend=backend,
                progress=step,
            )
            summary, ran = run.summary, ran + len(run.ran)
        done += sweep.n
        if progress is not None:
            progress(done, total)
        rows.append(sweep_row(combo, summary, _wall_s(folder)))
        write_sweep_csv(csv_path, rows, list(sweep.grid))
    return SweepResult(out.path, csv_path, rows, ran, kept)


def write_sweep_csv(path: Path, rows: list[dict[str, Any]], grid_keys: list[str]) -> None:
    """sweep.csv: the grid's keys, then ``SWEEP_COLUMNS``."""
    write_csv(path, [*grid_keys, *SWEEP_COLUMNS], rows)
