"""The paper's Table I from its protocol file: `gpnav sweep` of gpnav/protocols/table1.yaml, then
`gpnav report`; the record holds the report's Table I.

    python benchmarks/table1.py [--workers 2] [--out reports/table1] [--protocol FILE] [--dry-run]

The protocol (tasks, methods, localisation, trial counts, seeds) is the file: T1 with ground
truth and noisy localisation, T2 noisy and with ground truth, 10 trials each; T3 and T4 with
ground truth, 30 each; the real Environment A mesh with T1's start and goal, 10 (skipped where
../shared/data/env_a is absent); gp-rrt, grid-rrt, putn-like and the oracle on the same seeds.
The sweep runs into ``<out>/runs`` and resumes (a rerun runs only the trials it lacks); the
report goes to ``<out>/report``. ``--protocol`` runs another sweep file instead (a reduced copy
for a short check). Run it from the repository root; it calls ``python -m gpnav_cli`` with this
interpreter.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import common

PROTOCOL = common.ROOT / "gpnav" / "protocols" / "table1.yaml"


def markdown_table(path: Path) -> tuple[list[str], list[list[str]]]:
    """The header and rows of a Markdown table the report wrote (bold marks dropped)."""
    lines = [line for line in path.read_text().splitlines() if line.startswith("|")]
    cells = [[c.strip().replace("**", "") for c in line.strip("|").split("|")] for line in lines]
    return cells[0], cells[2:]


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--workers", type=int, default=1, help="trial worker processes")
    parser.add_argument("--out", type=Path, default=Path("reports/table1"))
    parser.add_argument("--protocol", type=Path, default=PROTOCOL, help="the sweep file")
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    args, record = common.start(__file__, __doc__, parser)

    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    cli = [sys.executable, "-m", "gpnav_cli"]
    runs, report_dir = args.out / "runs", args.out / "report"
    sweep = [*cli, "sweep", str(args.protocol), "--out", str(runs), "--workers", str(args.workers)]
    report = [*cli, "report", str(runs), "--out", str(report_dir)]
    for cmd in (sweep, report):
        print(" ".join(cmd), flush=True)
        if not args.dry_run and subprocess.run(cmd, env=env).returncode:
            sys.exit(f"table1: {cmd[3]} failed (its error above); the trial folders stand")
    if args.dry_run:
        return
    tables = report_dir / "tables"
    for name, title in (
        ("table_1", "Table I: mean +- std over successful trials, 95 % intervals (t; Wilson)"),
        ("method_comparison", "each method's path over the oracle's, and its success"),
    ):
        record.table(title, *markdown_table(tables / f"{name}.md"), show=False)
    with open(tables / "differences.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    tested = [r for r in rows if r["p_holm"] not in ("", "nan")]
    supported = [r for r in tested if r["supported"] == "True"]
    record.table(
        f"differences the trials support (Holm-adjusted p < 0.05): {len(supported)} of "
        f"{len(tested)} tested comparisons",
        ["env", "task", "loc.", "methods", "what", "a", "b", "test", "p (Holm)"],
        [
            [
                r["env"],
                r["task"],
                r["localization"],
                f"{r['method_a']} vs {r['method_b']}",
                r["what"],
                r["a"],
                r["b"],
                r["test"],
                f"{float(r['p_holm']):.2g}",
            ]
            for r in supported
        ],
        show=False,
    )
    record.write()


if __name__ == "__main__":
    main()
