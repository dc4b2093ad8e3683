"""A sweep's run (`gpnav sweep`): every combination of a checked sweep
(``gpnav.evaluation.sweep``) as an ordinary trial folder, and the sweep's table.

The combination (task, method, localisation, values) runs into ``DIR/<task>-<method>[-<loc>]/
<key>=<value>_...`` (``defaults`` without values); ``DIR/sweep.csv`` has a row a combination
(``SWEEP_COLUMNS`` after one column per grid key), rewritten as each finishes. A rerun skips
complete combinations and finishes the others' missing trials. ``estimate`` is the wall time a
run will take, printed before it starts.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpnav.errors import GpnavError
from gpnav.evaluation.backends import Backend
from gpnav.evaluation.sweep import DEFAULTS, SWEEP_COLUMNS, Combination, Sweep
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv, write_csv
from gpnav.runs.trials import run_trials


def combination_folder(root: Path, combo: Combination) -> RunFolder:
    """``root/<task>-<method>[-<localisation>]/<key>=<value>_...``."""
    group, name = combo.folder_parts()
    return RunFolder(root / group / name)


def table_folders(root: Path) -> list[Path]:
    """The trial folders of a sweep's combinations without grid values (``*/defaults``): the
    rows of Table I, which a grid's combinations (one row each per value) are not."""
    return [
        p for p in sorted(Path(root).glob(f"*/{DEFAULTS}")) if RunFolder(p).trials_csv.is_file()
    ]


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
    total = sum(c.n for c in combos)
    rows: list[dict[str, Any]] = []
    done = ran = kept = 0
    csv_path = out.sweep_csv
    for combo, scenario in zip(combos, scenarios, strict=True):
        folder = combination_folder(out.path, combo)
        summary = _finished(folder, combo.n)
        if summary is not None:
            kept += 1
        else:
            base = done

            def step(finished: int, _n: int, base: int = base) -> None:
                if progress is not None:
                    progress(base + finished, total)

            run = run_trials(
                scenario,
                combo.n,
                folder.path,
                combo.seed,
                combo.method,
                backend=backend,
                progress=step,
            )
            summary, ran = run.summary, ran + len(run.ran)
        done += combo.n
        if progress is not None:
            progress(done, total)
        rows.append(sweep_row(combo, summary, _wall_s(folder)))
        write_sweep_csv(csv_path, rows, sweep.grid_keys)
    return SweepResult(out.path, csv_path, rows, ran, kept)


def write_sweep_csv(path: Path, rows: list[dict[str, Any]], grid_keys: list[str]) -> None:
    """sweep.csv: the grid's keys, then ``SWEEP_COLUMNS``."""
    write_csv(path, [*grid_keys, *SWEEP_COLUMNS], rows)


# One trial's wall time on one worker, per metre of straight line from start to goal, by method;
# an installed method counts as gp-rrt. From the shipped Table I protocol's trials
# (docs/evaluation.md).
SECONDS_PER_M = {"gp-rrt": 0.12, "grid-rrt": 0.08, "putn-like": 0.06, "oracle": 0.05}
COMBINATION_S = 0.5  # what a combination costs beyond its trials (its oracle length, summary)
PARALLEL_SLOWDOWN = 1.8  # a trial's wall time beside others on a pool, over its time alone


@dataclass
class Estimate:
    """A run's wall time before it starts: ``trials`` to run, ``from_rows`` of them estimated
    from trials already in their folder (a resumed run), the rest from ``SECONDS_PER_M``."""

    trials: int
    from_rows: int
    wall_s: float


def estimate(sweep: Sweep, out_dir: str | Path, workers: int) -> Estimate:
    """The wall time of ``run_sweep(sweep, out_dir)`` on ``workers`` workers. A combination's
    trials take the mean wall time of those already in its folder, else ``SECONDS_PER_M`` of
    its method times its straight-line distance (``PARALLEL_SLOWDOWN`` times that on a pool).
    A combination runs its trials on at most ``workers`` workers at once, and the combinations
    run one after another."""
    trials = from_rows = 0
    wall = 0.0
    for combo in sweep.combinations():
        folder = combination_folder(Path(out_dir), combo)
        if _finished(folder, combo.n) is not None:
            continue
        rows = [r for r in _kept_rows(folder) if int(r["trial"]) < combo.n]
        todo = combo.n - len(rows)
        times = [float(r["wall_time_s"]) for r in rows if isinstance(r.get("wall_time_s"), float)]
        if times:
            per_trial = sum(times) / len(times)
            from_rows += todo
        else:
            rate = SECONDS_PER_M.get(combo.method, SECONDS_PER_M["gp-rrt"])
            per_trial = rate * sweep.blocks[combo.block].distance_m(combo.task)
            per_trial *= PARALLEL_SLOWDOWN if min(workers, todo) > 1 else 1.0
        trials += todo
        wall += COMBINATION_S + per_trial * math.ceil(todo / max(1, min(workers, todo)))
    return Estimate(trials, from_rows, wall)


def _kept_rows(folder: RunFolder) -> list[dict[str, Any]]:
    """The rows of a combination's trials.csv whose trajectory is written (what a rerun keeps)."""
    try:
        rows = read_trials_csv(folder.trials_csv)
    except GpnavError:
        return []
    return [r for r in rows if folder.trajectory_path(int(r["trial"])).is_file()]
