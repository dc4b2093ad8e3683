"""Table I's intervals, the differences table and Fig. 4's median band."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np
import pytest

from gpnav.evaluation.statistics import fisher_p, holm, t_interval, welch_p, wilson_interval
from gpnav.reporting.differences import differences, findings
from gpnav.reporting.figures import TrialSeries, median_band
from gpnav.reporting.runs import TrialRun, load_run
from gpnav.reporting.tables import method_comparison, table_one, to_csv, to_latex, to_markdown


def test_table_one_carries_t_and_wilson_intervals(synthetic_reports):
    run = load_run(synthetic_reports / "trial-A-T1")
    table = table_one([run])
    back = {r["method"]: r for r in csv.DictReader(io.StringIO(to_csv(table)))}
    for rec in table.records:
        mine = [r for r in run.rows if r["method"] == rec["method"]]
        k = sum(bool(r["success"]) for r in mine)
        lo, hi = wilson_interval(k, len(mine))
        assert (rec["success_ci_low"], rec["success_ci_high"]) == pytest.approx((lo, hi))
        assert float(back[rec["method"]]["success_ci_high"]) == pytest.approx(hi)
        ok = [r["path_length"] for r in mine if r["success"]]
        expect = t_interval(ok)
        got = (rec["path_length_ci_low"], rec["path_length_ci_high"])
        if len(ok) < 2:
            assert all(math.isnan(v) for v in got)
        else:
            assert got == pytest.approx(expect)
            assert got[0] < rec["path_length_mean"] < got[1]
    i = next(i for i, r in enumerate(table.records) if r["method"] == "grid-rrt")  # 1 success
    col = table.columns.index("path length (m)")
    assert table.columns[col + 1] == "95% CI" and table.cells[i][col + 1] == "–"
    j = next(i for i, r in enumerate(table.records) if r["method"] == "gp-rrt")  # 2 of 3
    success = table.columns.index("success")
    assert table.cells[j][success + 1] == "[21%, 94%]"  # Wilson for 2/3
    assert r"95\% CI" in to_latex(table) and "| 95% CI |" in to_markdown(table)


def test_method_comparison_carries_intervals(synthetic_reports):
    table = method_comparison([load_run(synthetic_reports / "trial-A-T1")])
    rec = next(r for r in table.records if r["method"] == "gp-rrt")
    scale = 1.0 / rec["oracle_length"]
    assert rec["length_over_oracle_ci_low"] == pytest.approx(rec["path_length_ci_low"] * scale)
    assert rec["success_ci_low"] == pytest.approx(wilson_interval(2, 3)[0])


def _run(tmp: Path, methods: dict[str, tuple[list[bool], list[float]]]) -> TrialRun:
    rows = []
    for method, (flags, lengths) in methods.items():
        for ok, length in zip(flags, lengths, strict=True):
            rows.append(
                {"trial": len(rows), "method": method, "success": ok, "path_length": length}
            )
    return TrialRun(tmp, rows, {"env": "B", "task": "T3"}, {})


def test_differences_test_every_pair_and_adjust_over_the_table(tmp_path):
    rng = np.random.default_rng(3)
    a_len = list(16.0 + 0.2 * rng.standard_normal(10))
    c_len = list(19.0 + 0.2 * rng.standard_normal(10))
    run = _run(
        tmp_path,
        {
            "gp-rrt": ([True] * 10, a_len),
            "grid-rrt": ([False] * 10, [5.0] * 10),
            "putn-like": ([True] * 9 + [False], c_len),
        },
    )
    table = differences([run])
    got = {(r["method_a"], r["method_b"], r["what"]): r for r in table.records}
    assert len(got) == 6  # three pairs, success and length each
    raw = [
        fisher_p(10, 10, 0, 10),
        welch_p(a_len, c_len[:9]),
        fisher_p(10, 10, 9, 10),
        fisher_p(0, 10, 9, 10),
    ]
    adjusted = holm(raw)  # the untested length comparisons stay out of the family
    for key, p_holm in zip(
        [
            ("gp-rrt", "grid-rrt", "success"),
            ("gp-rrt", "putn-like", "path length"),
            ("gp-rrt", "putn-like", "success"),
            ("grid-rrt", "putn-like", "success"),
        ],
        adjusted,
        strict=True,
    ):
        assert got[key]["p_holm"] == pytest.approx(p_holm)
    assert got[("gp-rrt", "grid-rrt", "success")]["supported"] is True
    assert got[("gp-rrt", "putn-like", "path length")]["supported"] is True
    assert got[("gp-rrt", "putn-like", "success")]["supported"] is False  # 10/10 vs 9/10
    assert got[("gp-rrt", "grid-rrt", "path length")]["supported"] is None  # no success
    (line,) = findings(table)
    assert line.startswith("B/T3 (gt): supported: gp-rrt succeeds more often than grid-rrt")
    assert "gp-rrt drives shorter paths than putn-like" in line and "1 not supported" in line
    assert "2 not tested" in line
    verdicts = [row[-1] for row in table.cells]
    assert verdicts.count("yes") == sum(map(sum, table.bold)) == 3


def test_a_small_sample_supports_nothing_and_says_so(synthetic_reports):
    table = differences([load_run(synthetic_reports / "trial-A-T1")])
    assert all(r["supported"] is not True for r in table.records)
    (line,) = findings(table)
    assert "no difference between methods is supported" in line
    assert differences([load_run(synthetic_reports / "trial-B-T3")]) is None


def _series(t_end: float, v: float, success: bool = True) -> TrialSeries:
    t = np.arange(0.0, t_end + 1e-9, 0.05)
    return TrialSeries("m", 0, success, "", {"t": t, "v": np.full(t.size, v)})


def test_median_band_pools_the_trials_running_in_each_second():
    trials = [_series(10.0, 0.2), _series(20.0, 0.4), _series(30.0, 0.6)]
    t, median, q25, q75 = median_band(trials, "v")
    np.testing.assert_allclose(np.diff(t), 1.0)
    assert t[0] == 0.5 and t[-1] == 20.5  # from 21 s on one trial is left: no band
    early, late = t < 10, (t > 11) & (t < 20)
    np.testing.assert_allclose(median[early], 0.4)
    np.testing.assert_allclose(q25[early], 0.2)  # as many samples of each: the pooled quartiles
    np.testing.assert_allclose(q75[early], 0.6)
    np.testing.assert_allclose(median[late], 0.5)  # the two still running
