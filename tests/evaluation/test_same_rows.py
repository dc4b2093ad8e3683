"""Same seed, same install: `gpnav trial` writes the same rows and trajectories whatever
``--workers`` and ``--backend`` run it (wall-clock columns aside)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from gpnav.evaluation.trial_record import WALL_CLOCK_KEYS
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv
from gpnav_cli.main import app

TRIALS = 2


def _trial(out: Path, *options: str) -> Path:
    args = ["trial", "--task", "T1", "--n", str(TRIALS), "--seed", "3", "--out", str(out)]
    result = CliRunner().invoke(app, [*args, *options])
    assert result.exit_code == 0, result.output
    return out


def _simulated(out: Path) -> list[dict]:
    rows = read_trials_csv(RunFolder(out).trials_csv)
    assert [r["trial"] for r in rows] == list(range(TRIALS))
    return [{k: v for k, v in r.items() if k not in WALL_CLOCK_KEYS} for r in rows]


def _trajectories(out: Path) -> list[dict[str, np.ndarray]]:
    folder = RunFolder(out)
    out_arrays = []
    for trial in range(TRIALS):
        with np.load(folder.trajectory_path(trial)) as npz:  # "row" holds the wall clock too
            out_arrays.append({k: npz[k] for k in npz.files if k != "row"})
    return out_arrays


def _assert_same(a: Path, b: Path) -> None:
    assert _simulated(a) == _simulated(b)
    for ta, tb in zip(_trajectories(a), _trajectories(b), strict=True):
        assert ta.keys() == tb.keys()
        for k in ta:
            np.testing.assert_array_equal(ta[k], tb[k], err_msg=k)


@pytest.fixture(scope="module")
def one_process(tmp_path_factory) -> Path:
    torch.set_num_threads(1)
    return _trial(tmp_path_factory.mktemp("w1") / "run", "--workers", "1")


def test_two_local_workers_write_one_process_rows(one_process, tmp_path):
    _assert_same(one_process, _trial(tmp_path / "w2", "--workers", "2"))


@pytest.mark.ray
def test_ray_writes_one_process_rows(one_process, tmp_path):
    pytest.importorskip("ray")
    _assert_same(one_process, _trial(tmp_path / "ray", "--backend", "ray", "--workers", "2"))
