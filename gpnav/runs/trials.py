"""Many trials of one scenario on a backend (``gpnav.evaluation.backends``), written so an
interrupted run resumes.

Outputs in ``out_dir`` (each written atomically):

- ``trials.csv``: one row a trial (``gpnav.runs.tables.FIRST_COLUMNS``, then the rest), sorted by
  trial; rewritten after every finished trial.
- ``trajectories/trial_NNN.npz``: the trajectory and the plans of trial NNN.
- ``summary.json``: success rate, mean and std of every metric (all trials and successful ones),
  the full configuration, gpnav version, environment, task, start, goal, method, localisation and
  the oracle's path length when it can be computed; for a loaded terrain, the options it was
  loaded with and what it was read as (``terrain_source``: kind, surface, units, cell size and
  the offset that maps trial coordinates back to the file's).
- ``bags/trial_NNN/`` (with ``record``): the trial's scans as a ROS2 MCAP bag.

Trial i runs with seed ``seed + i``. A trial counts as done when both its CSV row and its
trajectory exist; a rerun with the same configuration runs only the missing ones. Workers return
their results and only this process writes, so every backend resumes and writes alike.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json, write_npz
from gpnav.config import to_dict
from gpnav.errors import ConfigError, GpnavError, InputError
from gpnav.evaluation.backends import Backend, TrialOutput, TrialSpec, jobs_for
from gpnav.evaluation.metrics import summarise
from gpnav.evaluation.scenario import Scenario
from gpnav.ingest.scan import Scan
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv, write_trials_csv


@dataclass
class RunSummary:
    """What ``run_trials`` did; ``summary`` is the content of summary.json."""

    out_dir: Path
    ran: list[int]
    skipped: list[int]
    summary: dict[str, Any]


def write_output(folder: RunFolder, out: TrialOutput) -> None:
    """A finished trial's trajectory (and bag) in ``folder``, atomically."""
    write_npz(folder.trajectory_path(out.trial), **out.arrays, row=np.asarray(str(out.row)))
    record_scans(folder.bag_path(out.trial), out.scans)


def record_scans(path: Path, scans: list[Scan]) -> None:
    """A trial's scans as a ROS2 MCAP bag at ``path`` (nothing for no scans)."""
    from gpnav.ingest.writers import write_bag

    if not scans:
        return
    try:
        write_bag(path, scans, kind="mcap")
    except (OSError, ValueError) as exc:
        raise GpnavError(f"{path}: cannot write the trial's bag ({exc})") from exc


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
    from gpnav.evaluation.methods import method_source

    path = scenario.terrain_path
    source = method_source(spec.method)  # an installed method: its package and version
    return {
        "gpnav_version": __version__,
        **({} if source == "built-in" else {"method_source": source}),
        "env": scenario.env if scenario.env is not None else scenario.terrain.name,
        "terrain": None if path is None else str(Path(path).resolve()),
        "terrain_apron_m": scenario.apron_m,
        "terrain_options": scenario.terrain_options,
        "terrain_source": None if scenario.terrain is None else scenario.terrain.source,
        "task": scenario.label,
        "start": list(spec.start_xy),
        "goal": list(spec.goal_xy),
        "method": spec.method,
        "localization": spec.cfg.trial.localization,
        "seed": seed,
        "config": to_dict(spec.cfg),
    }


def _check_resumable(folder: RunFolder, header: dict[str, Any]) -> None:
    previous = folder.summary_path
    if not previous.is_file():
        return
    import json

    try:
        old = json.loads(previous.read_text())
    except (OSError, ValueError):
        return
    keys = ("config", "env", "terrain", "terrain_apron_m", "terrain_options", "start", "goal")
    for key in (*keys, "method", "seed"):
        if key in old and old[key] != header[key]:
            raise ConfigError(
                f"{folder.path}: holds trials of a different run ({key} differs); use another --out"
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
    folder = RunFolder(out_dir if out_dir is not None else scenario.default_dir(method))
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
    _check_resumable(folder, header)
    csv_path = folder.trials_csv
    rows = {
        int(r["trial"]): r
        for r in read_trials_csv(csv_path)
        if int(r["trial"]) < n and folder.trajectory_path(int(r["trial"])).is_file()
    }
    skipped = sorted(rows)
    todo = [i for i in range(n) if i not in rows]
    write_json(folder.summary_path, {**header, "status": "running"})
    if progress is not None:
        progress(len(rows), n)
    ran: list[int] = []

    def finish(out: TrialOutput) -> None:
        write_output(folder, out)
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
    write_json(folder.summary_path, summary)
    return RunSummary(folder.path, sorted(ran), skipped, summary)
