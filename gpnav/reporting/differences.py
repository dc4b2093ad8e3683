"""Which of Table I's differences between methods the trials support.

Within each task and localisation, every pair of methods is compared on success (Fisher's exact
test on the counts of successes and failures) and on path length (Welch's t test on the lengths
of their successful trials, the ones Table I averages). The p-values of every comparison in the
table form one family, adjusted with Holm's method; a difference is supported where its adjusted
p is below ``ALPHA`` (0.05). A comparison that cannot be made (fewer than two successful trials
in a method, or no spread in either's lengths) is listed as not tested and stays out of the
family.
"""

from __future__ import annotations

import math
from collections import defaultdict
from itertools import combinations
from typing import Any

from gpnav.evaluation.statistics import ALPHA, fisher_p, holm, welch_p
from gpnav.reporting.runs import TrialRun
from gpnav.reporting.tables import Group, Table, group_trials, success_cell, success_lengths

COLUMNS = [
    "env",
    "task",
    "loc.",
    "method A",
    "method B",
    "what",
    "A",
    "B",
    "test",
    "p",
    "Holm p",
    "supported",
]


def _p(value: float) -> str:
    if not math.isfinite(value):
        return "–"
    return f"{value:.2g}" if value < 0.001 else f"{value:.3f}"


def _pair(a: Group, b: Group) -> list[dict[str, Any]]:
    """The success and the path-length comparison of two rows of one task."""
    sa, sb = a.successes, b.successes
    la, lb = success_lengths(a), success_lengths(b)
    base = {
        "env": a.env,
        "task": a.task,
        "localization": a.localization,
        "method_a": a.method,
        "method_b": b.method,
    }
    return [
        {
            **base,
            "what": "success",
            "a": success_cell(int(sa.sum()), sa.size),
            "b": success_cell(int(sb.sum()), sb.size),
            "a_value": float(sa.mean()) if sa.size else math.nan,
            "b_value": float(sb.mean()) if sb.size else math.nan,
            "test": "Fisher exact",
            "p": fisher_p(int(sa.sum()), sa.size, int(sb.sum()), sb.size),
        },
        {
            **base,
            "what": "path length",
            "a": f"{la.mean():.1f} m (n={la.size})" if la.size else "–",
            "b": f"{lb.mean():.1f} m (n={lb.size})" if lb.size else "–",
            "a_value": float(la.mean()) if la.size else math.nan,
            "b_value": float(lb.mean()) if lb.size else math.nan,
            "test": "Welch t",
            "p": welch_p(la, lb),
        },
    ]


def differences(runs: list[TrialRun]) -> Table | None:
    """Every pair of methods of a task and localisation, tested on success and path length with
    Holm's adjustment over the whole table; None unless some task has several methods."""
    by_task: dict[tuple[str, str, str], list[Group]] = defaultdict(list)
    for g in group_trials(runs):
        by_task[(g.env, g.task, g.localization)].append(g)
    records = [
        rec for gs in by_task.values() for a, b in combinations(gs, 2) for rec in _pair(a, b)
    ]
    if not records:
        return None
    adjusted = holm([r["p"] for r in records])
    cells, bold = [], []
    for r, p_holm in zip(records, adjusted, strict=True):
        r["p_holm"] = float(p_holm)
        r["supported"] = bool(p_holm < ALPHA) if math.isfinite(p_holm) else None
        verdict = {True: "yes", False: "no", None: "not tested"}[r["supported"]]
        row = [r["env"], r["task"], r["localization"], r["method_a"], r["method_b"], r["what"]]
        cells.append(row + [r["a"], r["b"], r["test"], _p(r["p"]), _p(r["p_holm"]), verdict])
        bold.append([False] * (len(COLUMNS) - 1) + [r["supported"] is True])
    tested = sum(math.isfinite(p) for p in adjusted)
    caption = (
        "Each pair of methods of a task and localisation: success by Fisher's exact test on the "
        "success counts, path length (successful trials) by Welch's t test; two-sided. Holm p: "
        f"adjusted by Holm's method over the table's {tested} tested comparisons. Supported: "
        f"Holm p < {ALPHA}. Not tested: fewer than two successful trials in a method, or no "
        "spread in either's lengths."
    )
    title = "Differences between methods: which the trials support"
    return Table("differences", title, caption, COLUMNS, cells, bold, records)


def _said(r: dict[str, Any]) -> str:
    a_first = r["a_value"] > r["b_value"] if r["what"] == "success" else r["a_value"] < r["b_value"]
    first, second = ("a", "b") if a_first else ("b", "a")
    what = "succeeds more often" if r["what"] == "success" else "drives shorter paths"
    return (
        f"{r['method_' + first]} {what} than {r['method_' + second]} "
        f"({r[first]} vs {r[second]}; Holm p = {_p(r['p_holm'])})"
    )


def findings(table: Table) -> list[str]:
    """One sentence per task and localisation: the supported differences, and how many were
    not supported or not tested."""
    by_task: dict[tuple[str, str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in table.records:
        by_task[(r["env"], r["task"], r["localization"])].append(r)
    out = []
    for (env, task, loc), recs in by_task.items():
        yes = [r for r in recs if r["supported"] is True]
        no = sum(r["supported"] is False for r in recs)
        untested = sum(r["supported"] is None for r in recs)
        head = f"{env}/{task} ({loc}): "
        if yes:
            head += "supported: " + "; ".join(_said(r) for r in yes) + ". "
        else:
            head += "no difference between methods is supported. "
        tail = [f"{no} not supported (the gap could be chance)"] if no else []
        tail += [f"{untested} not tested"] if untested else []
        text = ", ".join(tail)
        out.append((head + text[:1].upper() + text[1:] + ("." if text else "")).rstrip())
    return out
