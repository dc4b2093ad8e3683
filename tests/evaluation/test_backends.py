"""Backends: the local pool and Ray actors give the same trials as one process, and resume."""

from __future__ import annotations

import shutil
import sys

import pytest
import torch
from test_trial import GOAL, START, gentle, small_cfg
from typer.testing import CliRunner

from gpnav.evaluation.backends import LocalBackend, RayBackend, ray_init_options
from gpnav.evaluation.scenario import Scenario
from gpnav.evaluation.trial_record import WALL_CLOCK_KEYS
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv
from gpnav.runs.trials import run_trials
from gpnav.simulation.terrain import Terrain
from gpnav_cli.main import app


def _scenario() -> Scenario:
    t = gentle()  # its raster alone: a loaded terrain, as the CLI sends to workers
    raster = Terrain(t.heights, t.geometry, t.name)
    return Scenario(small_cfg(), START, GOAL, None, raster, "custom", "gentle")


def _simulated(rows):
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in rows]


@pytest.fixture(scope="module")
def local_run(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("local") / "run"
    with LocalBackend(2) as pool:
        run_trials(_scenario(), 2, out, seed=11, backend=pool)
    return out


def test_the_local_pool_repeats_one_process(local_run, tmp_path):
    out = tmp_path / "serial"
    run_trials(_scenario(), 2, out, seed=11)
    assert _simulated(read_trials_csv(out / "trials.csv")) == _simulated(
        read_trials_csv(local_run / "trials.csv")
    )


@pytest.mark.ray
def test_ray_backend_gives_the_local_pools_rows_and_resumes(local_run, tmp_path):
    ray = pytest.importorskip("ray")
    ray.init(**ray_init_options(2))
    try:
        out = tmp_path / "ray"
        with RayBackend(2) as pool:
            run = run_trials(_scenario(), 2, out, seed=11, backend=pool)
            assert run.ran == [0, 1]
            rows = read_trials_csv(out / "trials.csv")
            assert _simulated(rows) == _simulated(read_trials_csv(local_run / "trials.csv"))
            RunFolder(out).trajectory_path(1).unlink()
            again = run_trials(_scenario(), 2, out, seed=11, backend=pool)
            assert again.ran == [1] and again.skipped == [0]
            assert _simulated(read_trials_csv(out / "trials.csv")) == _simulated(rows)
    finally:
        ray.shutdown()


def test_ray_backend_without_ray_is_one_line(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray fails, as where it is missing
    result = CliRunner().invoke(
        app, ["trial", "--task", "T3", "--n", "1", "--backend", "ray", "--out", str(tmp_path)]
    )
    assert result.exit_code == 2
    lines = result.output.strip().splitlines()
    assert len(lines) == 1 and "pip install" in lines[0] and "ray" in lines[0], result.output
    shutil.rmtree(tmp_path, ignore_errors=True)


def test_a_local_worker_that_dies_loses_only_its_trials(local_run, tmp_path):
    """SIGKILL one pool process while the trials are in flight: they run again in a fresh pool
    and the rows equal one process's."""
    import multiprocessing
    import os
    import signal
    import threading
    import time

    killed: list[int] = []

    def kill_first_worker() -> None:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not killed:
            workers = [p for p in multiprocessing.active_children() if p.pid]
            if workers:
                os.kill(workers[0].pid, signal.SIGKILL)
                killed.append(workers[0].pid)
            time.sleep(0.05)

    out = tmp_path / "killed"
    thread = threading.Thread(target=kill_first_worker)
    with LocalBackend(2) as pool:
        thread.start()
        run = run_trials(_scenario(), 2, out, seed=11, backend=pool)
    thread.join()
    assert killed and run.ran == [0, 1]
    assert _simulated(read_trials_csv(out / "trials.csv")) == _simulated(
        read_trials_csv(local_run / "trials.csv")
    )
