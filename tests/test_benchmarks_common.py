"""The benchmarks' shared helper: its timer, its record and the record's Markdown."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pytest

BENCHMARKS = Path(__file__).resolve().parents[1] / "benchmarks"
sys.path.insert(0, str(BENCHMARKS))

import common  # noqa: E402
import results  # noqa: E402


def test_timing_reports_median_min_and_max() -> None:
    t = common.Timing((0.003, 0.001, 0.002))
    assert (t.median_s, t.min_s, t.max_s) == (0.002, 0.001, 0.003)
    assert t.summary_ms() == {"median_ms": 2.0, "min_ms": 1.0, "max_ms": 3.0, "repeats": 3}
    assert len(common.time_each(lambda _: None, range(4)).times_s) == 4


def test_record_holds_commit_machine_command_and_tables(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    monkeypatch.setattr(sys, "argv", [str(BENCHMARKS / "bench_demo.py"), "--frames", "3"])
    record = common.Record("bench_demo.py", "A demo.\n\nMore.", argparse.Namespace(frames=3))
    record.table("speed", ["map", "ms"], [["50 x 50", 1.5], ["100 x 100", None]])
    record.note("speed-up 2.0x")
    path = record.write(tmp_path)
    assert path == tmp_path / "bench_demo.json"
    data = json.loads(path.read_text())
    assert data["command"] == "python benchmarks/bench_demo.py --frames 3"
    assert data["purpose"] == "A demo."
    assert data["arguments"] == {"frames": 3}
    assert set(data["commit"]) == {"sha", "dirty"}
    assert {"cpu", "cores", "python", "packages"} <= set(data["machine"])
    assert "numpy" in data["machine"]["packages"]
    assert data["tables"][0]["rows"] == [["50 x 50", 1.5], ["100 x 100", None]]
    assert "| 100 x 100 | - |" in capsys.readouterr().out
    assert "| 100 x 100 | - |" in results.section(data)


def test_no_record_writes_nothing(tmp_path: Path) -> None:
    record = common.Record("bench_demo.py", None, argparse.Namespace(no_record=True))
    assert record.write(tmp_path) is None
    assert not list(tmp_path.iterdir())


def test_a_transcribed_record_shows_where_its_figures_come_from() -> None:
    data = {
        "script": "benchmarks/bench_demo.py",
        "purpose": "A demo.",
        "source": "transcribed from benchmarks/RESULTS.md at abc1234",
        "command": "python benchmarks/bench_demo.py",
        "commit": {"sha": "abc1234", "dirty": False},
        "machine": {"cpu": "a CPU", "cores": 2},
        "date": "2026-12-20",
        "tables": [],
        "notes": ["figures"],
    }
    text = results.section(data)
    assert "transcribed from benchmarks/RESULTS.md at abc1234" in text


def test_results_md_is_what_the_records_give() -> None:
    assert results.RESULTS.read_text() == results.render(results.load()), (
        "benchmarks/RESULTS.md is stale: run python benchmarks/results.py"
    )
