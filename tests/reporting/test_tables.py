"""Table I and the method comparison on synthetic trial folders."""

from __future__ import annotations

import csv
import io
import math

import numpy as np
import pytest

from gpnav.errors import InputError
from gpnav.reporting.runs import load_run, load_runs
from gpnav.reporting.tables import method_comparison, table_one, to_csv, to_latex, to_markdown


def _csv_rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_table_one_means_match_trials_csv(synthetic_reports):
    runs = load_runs(sorted(p for p in synthetic_reports.iterdir() if p.name.startswith("trial")))
    table = table_one(runs.trials)
    keys = [(r["env"], r["task"], r["method"]) for r in table.records]
    assert keys == [
        ("A", "T1", "gp-rrt"),
        ("A", "T1", "grid-rrt"),
        ("A", "T1", "oracle"),
        ("B", "T3", "gp-rrt"),
    ]
    raw = _csv_rows(synthetic_reports / "trial-A-T1" / "trials.csv")
    for rec in table.records[:3]:
        mine = [r for r in raw if r["method"] == rec["method"]]
        success = [r["success"] == "True" for r in mine]
        ok = [r for r, s in zip(mine, success, strict=True) if s]
        assert rec["metrics_over"] == "successful" and ok
        for col in ("v_avg", "path_length", "max_roll", "max_pitch"):
            values = np.array([float(r[col]) for r in ok])
            assert rec[f"{col}_mean"] == pytest.approx(values.mean(), rel=1e-12)
            assert rec[f"{col}_std"] == pytest.approx(values.std(), rel=1e-12)
        assert rec["trials"] == len(mine)
        assert rec["success_rate"] == pytest.approx(sum(success) / len(mine))


def test_best_cells_are_bold_within_a_task(synthetic_reports):
    runs = load_runs([synthetic_reports / "trial-A-T1", synthetic_reports / "trial-B-T3"])
    table = table_one(runs.trials)
    col = table.columns.index("path length (m)")
    a_rows = [i for i, r in enumerate(table.records) if r["task"] == "T1"]
    lengths = [round(table.records[i]["path_length_mean"], 1) for i in a_rows]
    assert [table.bold[i][col] for i in a_rows] == [v == min(lengths) for v in lengths]
    success_col = table.columns.index("success")
    rates = [table.records[i]["success_rate"] for i in a_rows]
    assert [table.bold[i][success_col] for i in a_rows] == [v == max(rates) for v in rates]
    b_row = next(i for i, r in enumerate(table.records) if r["task"] == "T3")
    assert not any(table.bold[b_row]), "a task with a single row has no best"
    md = to_markdown(table)
    assert md.count("**") == 2 * sum(map(sum, table.bold))
    tex = to_latex(table)
    assert tex.count(r"\textbf{") == sum(map(sum, table.bold))
    assert r"$\pm$" in tex and r"\begin{tabular}" in tex
    back = list(csv.DictReader(io.StringIO(to_csv(table))))
    assert float(back[0]["v_avg_mean"]) == pytest.approx(table.records[0]["v_avg_mean"])


def test_a_row_without_success_is_marked_failed_and_averages_all(synthetic_reports):
    run = load_run(synthetic_reports / "trial-A-T1")
    for r in run.rows:
        if r["method"] == "grid-rrt":
            r["success"] = False
    table = table_one([run])
    i = next(i for i, r in enumerate(table.records) if r["method"] == "grid-rrt")
    assert table.cells[i][2] == "grid-rrt (failed)"
    lengths = [r["path_length"] for r in run.rows if r["method"] == "grid-rrt"]
    assert table.records[i]["path_length_mean"] == pytest.approx(np.mean(lengths))
    assert not any(table.bold[i][4:8]), "a failed row is never best on the driving metrics"


def test_method_comparison_uses_the_driven_oracle(synthetic_reports):
    run = load_run(synthetic_reports / "trial-A-T1")
    table = method_comparison([run])
    assert table is not None
    ok = {
        m: [r for r in run.rows if r["method"] == m and r["success"]]
        for m in ("gp-rrt", "grid-rrt", "oracle")
    }
    oracle = np.mean([r["path_length"] for r in ok["oracle"]])
    by_method = {r["method"]: r for r in table.records}
    for m in ("gp-rrt", "grid-rrt"):
        expect = np.mean([r["path_length"] for r in ok[m]]) / oracle
        assert by_method[m]["length_over_oracle"] == pytest.approx(expect)
        assert by_method[m]["oracle_source"] == "driven"
    assert by_method["gp-rrt"]["success_rate"] == pytest.approx(2 / 3)
    single = load_run(synthetic_reports / "trial-B-T3")
    assert method_comparison([single]) is None


def test_planned_oracle_length_is_the_fallback(synthetic_reports):
    run = load_run(synthetic_reports / "trial-A-T1")
    run.rows = [r for r in run.rows if r["method"] != "oracle"]
    table = method_comparison([run])
    rec = table.records[0]
    assert rec["oracle_source"] == "planned"
    assert rec["oracle_length"] == pytest.approx(math.hypot(8.0, 12.0))


def test_a_folder_that_is_no_run_is_an_input_error(tmp_path):
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "readme.txt").write_text("hello")
    with pytest.raises(InputError, match="not a gpnav run folder"):
        load_run(tmp_path / "notes")
    bad = tmp_path / "badcsv"
    bad.mkdir()
    (bad / "trials.csv").write_text("a,b\n1,2\n")
    with pytest.raises(InputError, match="no 'trial' column"):
        load_run(bad)
