"""Many trials of one task in a process pool, written so an interrupted run resumes.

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
trajectory exist; a rerun with the same configuration runs only the missing ones.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import multiprocessing as mp
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json, write_npz, write_text
from gpnav.config import GpnavConfig, to_dict
from gpnav.errors import ConfigError, InputError
from gpnav.evaluation.metrics import summarise
from gpnav.simulation.terrain import Terrain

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
class TrialSpec:
    """What every trial of a run shares (picklable, sent to the workers)."""

    terrain: Terrain | None  # None: the named environment, rebuilt in each worker
    env: str | None
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    cfg: GpnavConfig
    method: str
    out_dir: Path
    record: bool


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


def _terrain(spec: TrialSpec) -> Terrain:
    if spec.terrain is not None:
        return spec.terrain
    from gpnav.simulation.environments import environment

    return environment(spec.env or "")


def _run_one(spec: TrialSpec, trial: int, seed: int) -> dict[str, Any]:
    """One trial in a worker: run it, write its trajectory, return its CSV row."""
    import torch

    from gpnav.evaluation.trial import run_trial

    torch.set_num_threads(1)
    record = bag_path(spec.out_dir, trial) if spec.record else None
    result = run_trial(
        _terrain(spec),
        spec.start_xy,
        spec.goal_xy,
        spec.cfg,
        seed,
        record_path=record,
        method=spec.method,
    )
    row = {"trial": trial, "seed": seed, **result.row}
    write_npz(
        trajectory_path(spec.out_dir, trial),
        **result.trajectory,
        **result.plans,
        row=np.asarray(str(row)),
    )
    return row


def _format(value: Any) -> str:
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
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: _format(r.get(k, "")) for k in keys})
    write_text(path, buf.getvalue())


def _oracle_length(spec: TrialSpec) -> float | None:
    from gpnav.evaluation.oracle import oracle_path

    try:
        path = oracle_path(_terrain(spec), spec.start_xy, spec.goal_xy, spec.cfg.robot)
    except InputError:
        return None  # start or goal outside the terrain (run_trial reports that first)
    return None if path is None else float(path.length_m)  # None: no safe path exists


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
    n: int,
    cfg: GpnavConfig,
    out_dir: str | Path,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    env: str | None = None,
    terrain: Terrain | None = None,
    task: str | None = None,
    seed: int = 0,
    workers: int = 1,
    record: bool = False,
    method: str = "gp-rrt",
    progress: Callable[[int, int], None] | None = None,
    terrain_path: str | Path | None = None,
    terrain_apron_m: float = 0.0,
) -> RunSummary:
    """Run trials 0..n-1 (seed + i) of one task on ``env`` (a name) or ``terrain``.

    Trials already in ``out_dir`` are kept. ``progress(done, n)`` is called as trials finish.
    ``terrain_path``, the file ``terrain`` was loaded from (with ``terrain_apron_m``), is
    recorded for the report.
    """
    from gpnav.evaluation.methods import METHODS

    if n < 1:
        raise ConfigError(f"the number of trials must be at least 1, got {n}")
    if workers < 1:
        raise ConfigError(f"workers must be at least 1, got {workers}")
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r} (known: {', '.join(sorted(METHODS))})")
    if (terrain is None) == (env is None):
        raise ConfigError("give exactly one of an environment name and a terrain")
    out_dir = Path(out_dir)
    spec = TrialSpec(terrain, env, tuple(start_xy), tuple(goal_xy), cfg, method, out_dir, record)
    header = {
        "gpnav_version": __version__,
        "env": env if env is not None else terrain.name,
        "terrain": None if terrain_path is None else str(Path(terrain_path).resolve()),
        "terrain_apron_m": terrain_apron_m,
        "task": task,
        "start": list(spec.start_xy),
        "goal": list(spec.goal_xy),
        "method": method,
        "localization": cfg.trial.localization,
        "seed": seed,
        "config": to_dict(cfg),
    }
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

    def finish(row: dict[str, Any]) -> None:
        rows[int(row["trial"])] = row
        ran.append(int(row["trial"]))
        write_trials_csv(csv_path, list(rows.values()))
        if progress is not None:
            progress(len(rows), n)

    if workers == 1 or len(todo) <= 1:
        for i in todo:
            finish(_run_one(spec, i, seed + i))
    else:
        ctx = mp.get_context("spawn")
        with cf.ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
            futures = [pool.submit(_run_one, spec, i, seed + i) for i in todo]
            try:
                for fut in cf.as_completed(futures):
                    finish(fut.result())
            except BaseException:
                for fut in futures:
                    fut.cancel()
                raise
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
