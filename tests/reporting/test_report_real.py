"""`gpnav report` built from a small REAL run: a short closed-loop trial on gentle terrain, a short
`gpnav map` sequence of data/sample/ and a `gpnav plan` on one of its frames."""

from __future__ import annotations

import base64
import csv
import json
import re
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gpnav_cli.main import app

ROOT = Path(__file__).resolve().parents[2]
SAMPLE_NPZ = ROOT / "data" / "sample" / "npz"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="session")
def real_reports(tmp_path_factory) -> Path:
    """reports/ holding trial-sample-gentle/, map-sample/ and plan-sample/, made by real code."""
    import torch

    from gpnav.config import GpnavConfig, merge
    from gpnav.evaluation.scenario import Scenario
    from gpnav.runs.map_run import map_input
    from gpnav.runs.trials import run_trials
    from gpnav.simulation.sample import sample_terrain

    torch.set_num_threads(1)
    if not SAMPLE_NPZ.is_dir():
        pytest.skip("data/sample/npz is not present")
    root = tmp_path_factory.mktemp("real") / "reports"
    map_input(SAMPLE_NPZ, root / "map-sample", GpnavConfig(), frames=range(2, 4), figures=False)
    frame = root / "map-sample" / "frames" / "frame_000003.npz"
    result = CliRunner().invoke(
        app,
        [
            "plan",
            str(frame),
            "--goal",
            "4,2",
            "--out",
            str(root / "plan-sample"),
            "--seed",
            "3",
            "--iterations",
            "300",
        ],
    )
    assert result.exit_code in (0, 1), result.output
    cfg = merge(
        GpnavConfig(),
        {"trial": {"timeout_s": 20.0}, "planner": {"iterations": 300, "tau_crit": 0.6}},
    )
    scenario = Scenario(cfg, (-2.0, -1.0), (0.5, 0.0), None, sample_terrain(), "gentle", "sample")
    run_trials(scenario, 1, root / "trial-sample-gentle", seed=0)
    return root


def test_report_from_a_real_run(real_reports, tmp_path):
    out = tmp_path / "report"
    result = CliRunner().invoke(
        app,
        [
            "report",
            str(real_reports / "trial-sample-gentle"),
            str(real_reports / "map-sample"),
            str(real_reports / "plan-sample"),
            "--out",
            str(out),
            "--terrain",
            "sample",
        ],
    )
    assert result.exit_code == 0, result.output
    meta = json.loads((out / "report.json").read_text())

    # every file is written
    for name in ("report.html", "report.md", "report.json"):
        assert (out / name).stat().st_size > 0
    pngs = sorted((out / "figures").glob("*.png"))
    stems = {p.stem for p in pngs}
    trial_tag = next(s.removeprefix("fig5_attitude_") for s in stems if s.startswith("fig5"))
    expected = {
        "fig3_map-sample_frame_000003",
        f"fig4_velocity_{trial_tag}",
        f"fig5_attitude_{trial_tag}",
        "stage_times",
    }
    assert expected <= stems
    assert any(s.startswith("fig2_env_") for s in stems)
    for p in pngs:
        assert p.read_bytes().startswith(PNG_MAGIC)
        assert p.with_suffix(".pdf").read_bytes().startswith(b"%PDF")
    for suffix in (".csv", ".md", ".tex"):
        assert (out / "tables" / f"table_1{suffix}").stat().st_size > 0

    # the table's means equal those of trials.csv
    with open(real_reports / "trial-sample-gentle" / "trials.csv", newline="") as f:
        trials = list(csv.DictReader(f))
    ok = [r for r in trials if r["success"].lower() in ("true", "1")] or trials
    with open(out / "tables" / "table_1.csv", newline="") as f:
        (row,) = list(csv.DictReader(f))
    for col in ("v_avg", "path_length", "max_roll", "max_pitch"):
        assert float(row[f"{col}_mean"]) == pytest.approx(np.mean([float(r[col]) for r in ok]))
    assert int(row["trials"]) == len(trials)

    # the HTML holds the figures as embedded images
    html = (out / "report.html").read_text()
    embedded = re.findall(r"<img [^>]*src='data:image/png;base64,([A-Za-z0-9+/=]+)'", html)
    assert len(embedded) == len(pngs)
    assert {base64.b64decode(e) for e in embedded} == {p.read_bytes() for p in pngs}

    # the Fig. 3 plan is the plan run's goal and seed, recomputed
    assert "the goal and seed of plan-sample" in html
    assert isinstance(meta["skipped"], list)
