"""`gpnav report` on synthetic run folders: files, embedded images, skipped parts, CLI errors."""

from __future__ import annotations

import base64
import json
import re

import numpy as np
from typer.testing import CliRunner

from gpnav.reporting.figures import TrialSeries
from gpnav.reporting.report import safest_trial
from gpnav_cli.main import app

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_report_of_every_run_under_reports(synthetic_reports, tmp_path, monkeypatch):
    monkeypatch.chdir(synthetic_reports.parent)
    result = CliRunner().invoke(app, ["report"])
    assert result.exit_code == 0, result.output
    out = synthetic_reports / "report"
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    meta = json.loads((out / "report.json").read_text())
    pngs = sorted((out / "figures").glob("*.png"))
    names = {p.stem for p in pngs}
    assert {"fig2_env_A", "fig4_velocity_A_T1", "fig5_attitude_A_T1", "stage_times"} <= names
    assert any(n.startswith("fig3_map-synthetic_frame_000001") for n in names)
    for p in pngs:
        assert p.read_bytes().startswith(PNG_MAGIC)
        assert p.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
        assert f"figures/{p.name}" in md
    for stem in ("table_1", "method_comparison", "differences"):
        for suffix in (".csv", ".md", ".tex"):
            assert (out / "tables" / f"{stem}{suffix}").stat().st_size > 0
    embedded = re.findall(r"<img [^>]*src='data:image/png;base64,([A-Za-z0-9+/=]+)'", html)
    assert len(embedded) == len(pngs)
    assert all(base64.b64decode(e).startswith(PNG_MAGIC) for e in embedded)
    # intervals in Table I; the tests' verdict per task in both renderings
    assert "95% CI" in md and "Differences between methods" in html
    assert "What the trials support" in html and "A/T1 (gt): no difference" in md
    assert "src='figures/" not in html and "http" not in html.split("<body>")[1]
    # env B's trials have no trajectories: its figures are skipped and the report says so
    assert not any("B" in n and n.startswith(("fig2", "fig4", "fig5")) for n in names)
    assert any("trial-B-T3" in s for s in meta["skipped"])
    assert "trial-B-T3#0" in html and "Skipped" in md
    assert meta["gpnav_version"] and len(meta["runs"]) == 3


def test_frame_option_picks_the_frame(synthetic_reports, tmp_path):
    out = tmp_path / "out"
    runner = CliRunner()
    result = runner.invoke(
        app,
        [
            "report",
            str(synthetic_reports / "map-synthetic"),
            "--out",
            str(out),
            "--frame",
            "0",
            "--terrain",
            "A",
        ],
    )
    assert result.exit_code == 0, result.output
    assert (out / "figures" / "fig3_map-synthetic_frame_000000.png").is_file()
    assert not (out / "tables" / "table_1.csv").exists()
    meta = json.loads((out / "report.json").read_text())
    assert any("no trial run given" in s for s in meta["skipped"])
    missing = runner.invoke(
        app, ["report", str(synthetic_reports / "map-synthetic"), "--out", str(out), "--frame", "7"]
    )
    assert missing.exit_code == 0
    assert "no frame 7" in missing.output


def test_a_folder_that_is_no_run_exits_2_with_one_line(tmp_path):
    (tmp_path / "junk").mkdir()
    result = CliRunner().invoke(
        app, ["report", str(tmp_path / "junk"), "--out", str(tmp_path / "o")]
    )
    assert result.exit_code == 2
    lines = [ln for ln in result.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and "not a gpnav run folder" in lines[0]
    empty = CliRunner().invoke(app, ["report", str(tmp_path / "nope")])
    assert empty.exit_code == 2 and "no such run folder" in empty.output


def test_safest_trial_is_the_successful_one_with_least_attitude():
    t = np.linspace(0, 1, 5)

    def series(trial, success, amp):
        return TrialSeries(
            "m", trial, success, "", {"t": t, "roll": amp * np.sin(7 * t), "pitch": -amp * t}
        )

    trials = [series(0, True, 0.3), series(1, False, 0.01), series(2, True, 0.1)]
    assert safest_trial(trials).trial == 2
    assert safest_trial([series(3, False, 0.2), series(4, False, 0.1)]).trial == 4
