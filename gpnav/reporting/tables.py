"""Table I and the per-task method comparison, with CSV, Markdown and LaTeX writers.

Table I has one row per (environment, task, method, localisation). Its metric columns are mean
+- standard deviation over the row's successful trials (a failed trial's short path or low speed
says nothing about how the method drives); a row with no success is averaged over all its trials
and marked "(failed)", as the paper marks PUTN's T2 row. Non-finite cells are left out of a mean.
Roll and pitch are the per-trial maximum of |angle|, averaged over trials (the paper's "maximum
average"). The standard deviation is the population one (ddof = 0), as in ``summary.json``.
Success counts every trial.

Each metric and the success rate carry a 95 % interval in the column after them
(``gpnav.evaluation.statistics``): the Student t interval of the mean over the same trials as the
mean, and the Wilson score interval of the success rate. A mean of fewer than two values has none.

"Best" is judged within each task, among its rows, on the mean rounded as shown: the highest
v_avg and success rate, the lowest path length, max roll and max pitch; failed rows compete only
on success. Ties are all best; a task with one row has no best (a lone row wins trivially). Bold
says nothing of chance: whether two methods' difference is supported is ``differences``'s table.
"""

from __future__ import annotations

import csv
import io
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import write_text
from gpnav.evaluation.statistics import t_interval, wilson_interval
from gpnav.reporting.runs import TrialRun, as_bool

ORACLE_METHOD = "oracle"


@dataclass(frozen=True)
class Metric:
    """A Table I column: trials.csv column, header, unit, decimals and which way is better."""

    column: str
    header: str
    unit: str
    decimals: int
    higher_is_better: bool


TABLE_I_METRICS = (
    Metric("v_avg", "v_avg", "m/s", 2, True),
    Metric("path_length", "path length", "m", 1, False),
    Metric("max_roll", "max roll", "rad", 3, False),
    Metric("max_pitch", "max pitch", "rad", 3, False),
)


@dataclass
class Table:
    """A formatted table: ``cells`` as text, ``bold`` marks best cells, ``records`` the raw numbers
    (one dict a row, what the CSV holds)."""

    name: str
    title: str
    caption: str
    columns: list[str]
    cells: list[list[str]]
    bold: list[list[bool]]
    records: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Group:
    """The trials of one Table I row."""

    env: str
    task: str
    method: str
    localization: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    runs: list[TrialRun] = field(default_factory=list)

    @property
    def key(self) -> tuple[str, str, str, str]:
        return (self.env, self.task, self.method, self.localization)

    def values(self, column: str, only_successes: bool = False) -> np.ndarray:
        """Finite values of ``column`` over the group's trials (or its successful ones)."""
        out = []
        for r, ok in zip(self.rows, self.successes, strict=True):
            if only_successes and not ok:
                continue
            v = r.get(column)
            if isinstance(v, bool) or not isinstance(v, int | float):
                continue
            if math.isfinite(v):
                out.append(float(v))
        return np.asarray(out, dtype=float)

    @property
    def successes(self) -> np.ndarray:
        return np.asarray([as_bool(r.get("success", False)) for r in self.rows], dtype=bool)


def group_trials(runs: list[TrialRun]) -> list[Group]:
    """Trials of every run grouped by (env, task, method, localisation), in sorted key order."""
    groups: dict[tuple[str, str, str, str], Group] = {}
    for run in runs:
        for row in run.rows:
            key = (run.env, run.task, run.method_of(row), run.localization_of(row))
            g = groups.setdefault(key, Group(*key))
            g.rows.append(row)
            if run not in g.runs:
                g.runs.append(run)
    return [groups[k] for k in sorted(groups)]


def mean_std(values: np.ndarray) -> tuple[float, float]:
    """Mean and population standard deviation (NaN for no values)."""
    if values.size == 0:
        return math.nan, math.nan
    return float(np.mean(values)), float(np.std(values))


def _fmt(mean: float, std: float, decimals: int) -> str:
    if not math.isfinite(mean):
        return "–"
    return f"{mean:.{decimals}f} ± {std:.{decimals}f}"


def fmt_interval(lo: float, hi: float, decimals: int, percent: bool = False) -> str:
    """``[lo, hi]`` as shown in a table's interval column (a rate in per cent); "–" for none."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return "–"
    if percent:
        return f"[{100 * lo:.0f}%, {100 * hi:.0f}%]"
    return f"[{lo:.{decimals}f}, {hi:.{decimals}f}]"


def success_cell(successes: int, trials: int) -> str:
    """``k/n (rate%)``."""
    return f"{successes}/{trials} ({100 * successes / trials:.0f}%)" if trials else "–"


CI = "95% CI"


def _best_flags(values: list[float], higher: bool) -> list[bool]:
    finite = [v for v in values if math.isfinite(v)]
    if len(values) < 2 or not finite:
        return [False] * len(values)
    best = max(finite) if higher else min(finite)
    return [
        math.isfinite(v) and math.isclose(v, best, rel_tol=1e-12, abs_tol=1e-12) for v in values
    ]


def _mark_best(
    cells_bold: list[list[bool]],
    tasks: list[tuple[str, str]],
    col: int,
    values: list[float],
    higher: bool,
) -> None:
    by_task: dict[tuple[str, str], list[int]] = defaultdict(list)
    for i, t in enumerate(tasks):
        by_task[t].append(i)
    for idx in by_task.values():
        for i, flag in zip(idx, _best_flags([values[i] for i in idx], higher), strict=True):
            cells_bold[i][col] = flag


def table_one(runs: list[TrialRun]) -> Table:
    """Table I: per env, task, method, localisation: metrics as mean ± std, success rate, trials,
    each with its 95 % interval."""
    groups = group_trials(runs)
    columns = ["env", "task", "method", "loc."]
    for m in TABLE_I_METRICS:
        columns += [f"{m.header} ({m.unit})", CI]
    columns += ["success", CI, "trials"]
    cells: list[list[str]] = []
    records: list[dict[str, Any]] = []
    for g in groups:
        rec: dict[str, Any] = dict(
            zip(("env", "task", "method", "localization"), g.key, strict=True)
        )
        succ = g.successes
        rec["metrics_over"] = "successful" if succ.any() else "all (none succeeded)"
        method = g.method if succ.any() else f"{g.method} (failed)"
        row = [g.env, g.task, method, g.localization]
        for m in TABLE_I_METRICS:
            values = g.values(m.column, only_successes=bool(succ.any()))
            mean, std = mean_std(values)
            lo, hi = t_interval(values)
            rec[f"{m.column}_mean"], rec[f"{m.column}_std"] = mean, std
            rec[f"{m.column}_ci_low"], rec[f"{m.column}_ci_high"] = lo, hi
            row += [_fmt(mean, std, m.decimals), fmt_interval(lo, hi, m.decimals)]
        rec["success_rate"] = float(succ.mean()) if succ.size else math.nan
        rec["success_ci_low"], rec["success_ci_high"] = wilson_interval(
            int(succ.sum()), int(succ.size)
        )
        rec["successes"], rec["trials"] = int(succ.sum()), int(succ.size)
        row += [
            success_cell(rec["successes"], rec["trials"]),
            fmt_interval(rec["success_ci_low"], rec["success_ci_high"], 0, percent=True),
            str(succ.size),
        ]
        cells.append(row)
        records.append(rec)
    bold = [[False] * len(columns) for _ in cells]
    tasks = [(r["env"], r["task"]) for r in records]
    for j, m in enumerate(TABLE_I_METRICS):
        shown = [
            round(r[f"{m.column}_mean"], m.decimals) if r["successes"] else math.nan
            for r in records
        ]
        _mark_best(bold, tasks, 4 + 2 * j, shown, m.higher_is_better)
    rates = [r["success_rate"] for r in records]
    _mark_best(bold, tasks, 4 + 2 * len(TABLE_I_METRICS), rates, True)
    caption = (
        "Mean ± std over the successful trials of a row ((failed): no trial succeeded, so over "
        "all). Roll and pitch: the per-trial maximum of |angle|, averaged over trials. Success: "
        "over every trial. 95% CI: Student t interval of the mean (none below two values), "
        "Wilson score interval of the success rate. Bold: best mean within a task with several "
        "rows (highest v_avg and success, lowest length, roll and pitch), chance not judged: see "
        "the differences table. Loc.: localisation (gt = ground truth, noisy = drift-and-noise "
        "model)."
    )
    return Table("table_1", "Table I: trial statistics", caption, columns, cells, bold, records)


def _oracle_length_from_summary(summary: dict[str, Any]) -> float:
    """The ground-truth oracle's planned path length that the runner records in a trial summary
    (``oracle_length_m``), else NaN."""
    v = summary.get("oracle_length_m")
    if isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v):
        return float(v)
    return math.nan


def method_comparison(runs: list[TrialRun]) -> Table | None:
    """Per task, each method's mean path length of its successful trials over the oracle's, and
    its success rate; None unless some task has several methods.

    The oracle length is that of the driven ``oracle`` method's successful trials in the same task
    when they exist (same controller, so the ratio compares like with like), else the planned
    oracle path length the trial summary records."""
    groups = group_trials(runs)
    by_task: dict[tuple[str, str], list[Group]] = defaultdict(list)
    for g in groups:
        by_task[(g.env, g.task)].append(g)
    if not any(len({g.method for g in gs}) > 1 for gs in by_task.values()):
        return None
    columns = [
        "env",
        "task",
        "method",
        "loc.",
        "path length (m)",
        CI,
        "oracle length (m)",
        "length / oracle",
        CI,
        "success",
        CI,
    ]
    cells, records = [], []
    for (env, task), gs in sorted(by_task.items()):
        oracle_groups = [g for g in gs if g.method == ORACLE_METHOD]
        oracle_len, source = math.nan, "none"
        if oracle_groups:
            lengths = np.concatenate([success_lengths(g) for g in oracle_groups])
            if lengths.size:
                oracle_len, source = float(np.mean(lengths)), "driven"
        if not math.isfinite(oracle_len):
            planned = [_oracle_length_from_summary(r.summary) for g in gs for r in g.runs]
            planned = [v for v in planned if math.isfinite(v)]
            if planned:
                oracle_len, source = float(np.mean(planned)), "planned"
        scale = 1.0 / oracle_len if math.isfinite(oracle_len) and oracle_len > 0 else math.nan
        for g in gs:
            lengths = success_lengths(g)
            length = float(lengths.mean()) if lengths.size else math.nan
            lo, hi = t_interval(lengths)
            succ = g.successes
            k, n = int(succ.sum()), int(succ.size)
            s_lo, s_hi = wilson_interval(k, n)
            rec = {
                "env": env,
                "task": task,
                "method": g.method,
                "localization": g.localization,
                "path_length_success_mean": length,
                "path_length_ci_low": lo,
                "path_length_ci_high": hi,
                "oracle_length": oracle_len,
                "oracle_source": source,
                "length_over_oracle": length * scale,
                "length_over_oracle_ci_low": lo * scale,
                "length_over_oracle_ci_high": hi * scale,
                "success_rate": k / n if n else math.nan,
                "success_ci_low": s_lo,
                "success_ci_high": s_hi,
                "successes": k,
                "trials": n,
            }
            records.append(rec)
            cells.append(
                [
                    env,
                    task,
                    g.method,
                    g.localization,
                    "–" if not math.isfinite(length) else f"{length:.1f}",
                    fmt_interval(lo, hi, 1),
                    "–" if not math.isfinite(oracle_len) else f"{oracle_len:.1f} ({source})",
                    "–"
                    if not math.isfinite(rec["length_over_oracle"])
                    else f"{length * scale:.2f}",
                    fmt_interval(lo * scale, hi * scale, 2),
                    success_cell(k, n),
                    fmt_interval(s_lo, s_hi, 0, percent=True),
                ]
            )
    bold = [[False] * len(columns) for _ in cells]
    tasks = [(r["env"], r["task"]) for r in records]
    contenders = [r["method"] != ORACLE_METHOD for r in records]
    ratios = [
        r["length_over_oracle"] if c else math.nan for r, c in zip(records, contenders, strict=True)
    ]
    rates = [r["success_rate"] if c else math.nan for r, c in zip(records, contenders, strict=True)]
    _mark_best(bold, tasks, 7, ratios, False)
    _mark_best(bold, tasks, 9, rates, True)
    caption = (
        "Path length: mean over successful trials. Oracle: the driven oracle method's successful "
        "trials where run (driven), else the ground-truth shortest safe path (planned). 95% CI: "
        "Student t interval of the mean length (and of the ratio, the oracle length taken as "
        "fixed), Wilson score interval of the success rate. Bold: best non-oracle method within "
        "a task, chance not judged: see the differences table."
    )
    return Table(
        "method_comparison",
        "Methods per task: path length over the oracle's, success",
        caption,
        columns,
        cells,
        bold,
        records,
    )


def success_lengths(g: Group) -> np.ndarray:
    """Finite path lengths of the group's successful trials, m."""
    return np.asarray(
        [
            float(r["path_length"])
            for r in g.rows
            if as_bool(r.get("success", False)) and _finite(r.get("path_length"))
        ],
        dtype=float,
    )


def _finite(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


def to_csv(table: Table) -> str:
    """The raw records (means and stds as separate numbers) as CSV."""
    if not table.records:
        return ",".join(table.columns) + "\n"
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(table.records[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(table.records)
    return buf.getvalue()


def to_markdown(table: Table) -> str:
    """A GitHub-flavoured Markdown table with best cells in **bold**."""
    lines = ["| " + " | ".join(table.columns) + " |", "|" + "---|" * len(table.columns)]
    for row, bold in zip(table.cells, table.bold, strict=True):
        cells = [f"**{c}**" if b else c for c, b in zip(row, bold, strict=True)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


_LATEX_ESCAPES = {
    "&": r"\&",
    "%": r"\%",
    "_": r"\_",
    "#": r"\#",
    "$": r"\$",
    "±": r"$\pm$",
    "–": "--",
    "/": "/",
}


def _latex(text: str) -> str:
    return "".join(_LATEX_ESCAPES.get(ch, ch) for ch in text)


def to_latex(table: Table) -> str:
    """A booktabs ``table`` environment with best cells in \\textbf."""
    spec = "l" * 4 + "r" * (len(table.columns) - 4)
    lines = [
        r"\begin{table}[t]",
        r"\centering",
        r"\small",
        rf"\begin{{tabular}}{{{spec}}}",
        r"\toprule",
        " & ".join(_latex(c) for c in table.columns) + r" \\",
        r"\midrule",
    ]
    for row, bold in zip(table.cells, table.bold, strict=True):
        cells = [
            rf"\textbf{{{_latex(c)}}}" if b else _latex(c) for c, b in zip(row, bold, strict=True)
        ]
        lines.append(" & ".join(cells) + r" \\")
    lines += [
        r"\bottomrule",
        r"\end{tabular}",
        rf"\caption{{{_latex(table.caption)}}}",
        rf"\label{{tab:{table.name}}}",
        r"\end{table}",
    ]
    return "\n".join(lines) + "\n"


def write_table(table: Table, out_dir: Path) -> list[Path]:
    """``NAME.csv``, ``NAME.md`` and ``NAME.tex`` in ``out_dir``, atomically."""
    paths = []
    for suffix, text in (
        (".csv", to_csv(table)),
        (".md", to_markdown(table)),
        (".tex", to_latex(table)),
    ):
        p = out_dir / f"{table.name}{suffix}"
        write_text(p, text)
        paths.append(p)
    return paths
