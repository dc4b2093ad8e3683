"""A method of one's own: the example package examples/gpnav-straight-line, really installed
(pip into a folder of its own), found through the entry-point group gpnav.methods, run by the CLI
in a trial and a sweep, and compared in the report."""

from __future__ import annotations

import csv
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "gpnav-straight-line"


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    """The example package installed by pip into a folder that only these tests' subprocesses
    see (the environment the tests run in is left as it was)."""
    work = tmp_path_factory.mktemp("plugin")
    source = work / "src"
    shutil.copytree(EXAMPLE, source)  # the build's files stay out of the checkout
    target = work / "site"
    cmd = [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation"]
    done = subprocess.run(
        [*cmd, "--no-index", "--quiet", "--target", str(target), str(source)],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    return target


def _gpnav(site: Path, cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    path = os.pathsep.join([str(ROOT), str(site), os.environ.get("PYTHONPATH", "")])
    env = {**os.environ, "PYTHONPATH": path, "OMP_NUM_THREADS": "1", "COLUMNS": "200"}
    return subprocess.run(
        [sys.executable, "-m", "gpnav_cli", *args], cwd=cwd, env=env, capture_output=True, text=True
    )


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_the_installed_method_is_listed_and_runs_a_trial(site, tmp_path):
    listed = _gpnav(site, tmp_path, "trial", "--list-methods")
    assert listed.returncode == 0, listed.stderr
    line = next(x for x in listed.stdout.splitlines() if x.strip().startswith("straight-line"))
    assert "gpnav-straight-line 0.1.0" in line and "blind to the terrain" in line
    run = _gpnav(
        site, tmp_path, "trial", "--task", "T1", "--n", "1", "--method", "straight-line",
        "--workers", "1", "--out", str(tmp_path / "t1"),
    )  # fmt: skip
    assert run.returncode == 0, run.stderr
    folder = tmp_path / "t1-straight-line"
    (row,) = _rows(folder / "trials.csv")
    assert row["end_reason"] and int(row["plans"]) >= 1  # it planned, drove and ended
    summary = json.loads((folder / "summary.json").read_text())
    assert summary["method"] == "straight-line"
    assert summary["method_source"].startswith("gpnav-straight-line 0.1.0")
    unknown = _gpnav(site, tmp_path, "trial", "--task", "T1", "--method", "teleport")
    assert unknown.returncode == 2 and "straight-line" in unknown.stderr.strip().splitlines()[-1]


def test_the_installed_method_runs_in_a_sweep_beside_the_oracle_and_in_the_report(site, tmp_path):
    (tmp_path / "mine.yaml").write_text("tasks: [T1]\nmethods: [straight-line, oracle]\nn: 1\n")
    out = tmp_path / "sweep"
    run = _gpnav(site, tmp_path, "sweep", "mine.yaml", "--out", str(out), "--workers", "1")
    assert run.returncode == 0, run.stderr
    assert [r["method"] for r in _rows(out / "sweep.csv")] == ["straight-line", "oracle"]
    report = _gpnav(site, tmp_path, "report", str(out), "--out", str(tmp_path / "report"))
    assert report.returncode == 0, report.stderr
    table = _rows(tmp_path / "report" / "tables" / "table_1.csv")
    assert sorted(r["method"] for r in table) == ["oracle", "straight-line"]
