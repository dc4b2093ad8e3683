"""Many trials of one scenario on a backend (``gpnav.evaluation.backends``), written so an
interrupted run resumes.

Outputs in ``out_dir`` (each written atomically):

- ``trials.csv``: one row a trial (``trial``, ``seed``, ``success``, ``end_reason``, ``time_s``,
  ``v_avg``, ``path_length``, ``max_roll``, ``max_pitch``, ``replans``, then the rest), sorted by
  trial; rewritten after every finished trial.
- ``trajectories/trial_NNN.npz``: the trajectory and the plans of trial NNN.
- ``summary.json``: success rate, mean and std of every metric (all trials and successful ones),
  the full configuration, gpnav version, environment, task, start, goal, method, localisation and
  the oracle's path length when it can be computed.
- ``bags/trial_NNN/`` (with ``record``): the trial's scans as a ROS2 MCAP bag.

Trial i runs with seed ``seed + i``. A trial counts as done when both its CSV row and its
trajectory exist; a rerun with the same configuration runs only the missing ones. Workers return
their results and only this process writes, so every backend resumes and writes alike.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json, write_npz, write_text
from gpnav.config import to_dict
from gpnav.errors import ConfigError, InputError
from gpnav.evaluation.backends import Backend, TrialOutput, TrialSpec, jobs_for
from gpnav.evaluation.metrics import summarise
from gpnav.evaluation.scenario import Scenario

FIRST_COLUMNS = (
    "trial",
    "seed",
    "success",
    "end_reason",
    "time_s",
    "v_avg",
    "path_length",
    "max_roll",
    "max_pitch",
    "replans",
)


@dataclass
class RunSummary:
    """What ``run_trials`` did; ``summary`` is the content of summary.json."""

    out_dir: Path
    ran: list[int]
    skipped: list[int]
    summary: dict[str, Any]


def trajectory_path(out_dir: Path, trial: int) -> Path:
    return Path(out_dir) / "trajectories" / f"trial_{trial:03d}.npz"


def bag_path(out_dir: Path, trial: int) -> Path:
    return Path(out_dir) / "bags" / f"trial_{trial:03d}"


def write_output(out_dir: Path, out: TrialOutput) -> None:
    """A finished trial's trajectory (and bag) under ``out_dir``, atomically."""
    write_npz(trajectory_path(out_dir, out.trial), **out.arrays, row=np.asarray(str(out.row)))
    if out.scans:
        from gpnav.evaluation.trial import record_scans

        record_scans(bag_path(out_dir, out.trial), out.scans)


def format_cell(value: Any) -> str:
    """A value as a trials.csv cell (bools as True/False, floats by repr)."""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, float | np.floating):
        return repr(float(value))
    return str(value)


def parse_cell(text: str) -> Any:
    """A CSV cell as bool, int, float (NaN for 'nan') or the text itself."""
    s = text.strip()
    low = s.lower()
    if low in ("true", "false"):
        return low == "true"
    for cast in (int, float):
        try:
            return cast(s)
        except ValueError:
            pass
    return s


def read_trials_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``trials.csv`` with parsed cells ([] when there is none); ``InputError`` for a
    file that is unreadable or has no ``trial`` column of whole numbers."""
    path = Path(path)
    if not path.is_file():
        return []
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = [{k: parse_cell(v or "") for k, v in row.items() if k} for row in reader]
            columns = reader.fieldnames or []
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise InputError(f"unreadable CSV ({type(exc).__name__})", path) from exc
    if "trial" not in columns or not all(isinstance(r.get("trial"), int) for r in rows):
        raise InputError("not a gpnav trials.csv (no 'trial' column of whole numbers)", path)
    return rows


def write_trials_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """All rows, sorted by trial, FIRST_COLUMNS first."""
    rows = sorted(rows, key=lambda r: int(r["trial"]))
    keys = list(FIRST_COLUMNS) + [k for k in rows[0] if k not in FIRST_COLUMNS] if rows else []
    write_csv(path, keys, rows)


def write_csv(path: Path, keys: list[str], rows: list[dict[str, Any]]) -> None:
    """``rows`` under the header ``keys`` (cells by ``format_cell``), written atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: format_cell(r.get(k, "")) for k in keys})
    write_text(path, buf.getvalue())


def _oracle_length(spec: TrialSpec) -> float | None:
    from gpnav.evaluation.backends import _terrain
    from gpnav.evaluation.oracle import oracle_path

    try:
        path = oracle_path(_terrain(spec), spec.start_xy, spec.goal_xy, spec.cfg.robot)
    except InputError:
        return None  # start or goal outside the terrain (run_trial reports that first)
    return None if path is None else float(path.length_m)  # None: no safe path exists


def _header(scenario: Scenario, spec: TrialSpec, seed: int) -> dict[str, Any]:
    """What summary.json says of the run before its results; what a resumed run must match."""
    path = scenario.terrain_path
    return {
        "gpnav_version": __version__,
        "env": scenario.env if scenario.env is not None else scenario.terrain.name,
        "terrain": None if path is None else str(Path(path).resolve()),
        "terrain_apron_m": scenario.apron_m,
        "task": scenario.label,
        "start": list(spec.start_xy),
        "goal": list(spec.goal_xy),
        "method": spec.method,
        "localization": spec.cfg.trial.localization,
        "seed": seed,
        "config": to_dict(spec.cfg),
    }


def _check_resumable(out_dir: Path, header: dict[str, Any]) -> None:
    previous = out_dir / "summary.json"
    if not previous.is_file():
        return
    import json

    try:
        old = json.loads(previous.read_text())
    except (OSError, ValueError):
        return
    for key in ("config", "env", "terrain", "terrain_apron_m", "start", "goal", "method", "seed"):
        if key in old and old[key] != header[key]:
            raise ConfigError(
                f"{out_dir}: holds trials of a different run ({key} differs); use another --out"
            )


def run_trials(
    scenario: Scenario,
    n: int,
    out_dir: str | Path | None = None,
    seed: int = 0,
    method: str = "gp-rrt",
    record: bool = False,
    backend: Backend | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunSummary:
    """Run trials 0..n-1 (seed + i) of ``scenario`` with ``method`` into ``out_dir`` (default
    ``scenario.default_dir(method)``) on ``backend`` (default: this process alone).

    Trials already in ``out_dir`` are kept. ``progress(done, n)`` is called as trials finish.
    """
    from gpnav.evaluation.methods import check_method

    if n < 1:
        raise ConfigError(f"the number of trials must be at least 1, got {n}")
    check_method(method)
    if (scenario.terrain is None) == (scenario.env is None):
        raise ConfigError("give exactly one of an environment name and a terrain")
    out_dir = Path(out_dir) if out_dir is not None else scenario.default_dir(method)
    cfg, terrain = scenario.cfg, scenario.terrain
    spec = TrialSpec(
        terrain,
        scenario.env,
        tuple(scenario.start_xy),
        tuple(scenario.goal_xy),
        cfg,
        method,
        record,
    )
    header = _header(scenario, spec, seed)
    _check_resumable(out_dir, header)
    csv_path = out_dir / "trials.csv"
    rows = {
        int(r["trial"]): r
        for r in read_trials_csv(csv_path)
        if int(r["trial"]) < n and trajectory_path(out_dir, int(r["trial"])).is_file()
    }
    skipped = sorted(rows)
    todo = [i for i in range(n) if i not in rows]
    write_json(out_dir / "summary.json", {**header, "status": "running"})
    if progress is not None:
        progress(len(rows), n)
    ran: list[int] = []

    def finish(out: TrialOutput) -> None:
        write_output(out_dir, out)
        row = out.row
        rows[int(row["trial"])] = row
        ran.append(int(row["trial"]))
        write_trials_csv(csv_path, list(rows.values()))
        if progress is not None:
            progress(len(rows), n)

    (backend or Backend()).run(jobs_for(spec, todo, seed), finish)
    ordered = [rows[i] for i in sorted(rows)]
    summary = {
        **header,
        "status": "complete",
        "oracle_length_m": _oracle_length(spec),
        **summarise(ordered),
    }
    oracle = summary["oracle_length_m"]
    if oracle:
        ratios = np.array([float(r["path_length"]) / oracle for r in ordered if r["success"]])
        summary["path_length_over_oracle"] = (
            {"mean": float(ratios.mean()), "std": float(ratios.std()), "n": int(ratios.size)}
            if ratios.size
            else None
        )
    write_json(out_dir / "summary.json", summary)
    return RunSummary(out_dir, sorted(ran), skipped, summary)
