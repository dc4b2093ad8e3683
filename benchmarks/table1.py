"""The paper's Table I at its trial counts and localisation, with every baseline on the same seeds.

    python benchmarks/table1.py [--workers 2] [--out reports/table1] [--rows T1,T3] [--max-trials 6]
                                [--env-a-mesh /work/shared/data/env_a] [--dry-run]

Rows (the paper's, Sec. IV and Table I; T2's count is not given, it runs T1's 10):

- T1 (env A): ground truth and noisy localisation (the paper's ALOAM rows), 10 trials each;
- T2 (env B): noisy localisation (the paper's row) and ground truth (gpnav's target), 10 each;
- T3, T4 (env B): ground truth, 30 trials each;
- env A mesh: the real Environment A mesh (``--terrain <dir> --apron 6 --preset A``) with T1's
  start (-8, 8) and goal (0, -4), ground truth, 10 trials.

Each row runs gp-rrt, grid-rrt, putn-like and the oracle on the same seeds (0 .. n-1), each into
its own folder under ``--out`` (``<row>[-<method>][-noisy]``, the names ``gpnav trial`` gives),
then ``gpnav report`` writes Table I and the figures to ``<out>/report``; its Table I goes into
the record too. Trial folders resume: a
rerun runs only the trials a folder lacks, so an interrupted table picks up where it stopped.
``--max-trials`` caps every row's count (short checks; a later full run adds the rest).
Run it from the repository root; it calls ``python -m gpnav_cli`` with this interpreter.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import common

METHODS = "gp-rrt,grid-rrt,putn-like,oracle"


@dataclass(frozen=True)
class Row:
    """One block of Table I: a task (or a terrain with start and goal), a localisation, a count."""

    name: str  # folder name under --out
    where: tuple[str, ...]  # gpnav trial options that pick the terrain, start and goal
    localization: str
    trials: int


def rows(env_a_mesh: Path) -> list[Row]:
    mesh = (
        "--terrain",
        str(env_a_mesh),
        "--apron",
        "6",
        "--preset",
        "A",
        "--start",
        "-8,8",
        "--goal",
        "0,-4",
    )
    return [
        Row("T1", ("--task", "T1"), "gt", 10),
        Row("T1", ("--task", "T1"), "noisy", 10),
        Row("T2", ("--task", "T2"), "noisy", 10),
        Row("T2", ("--task", "T2"), "gt", 10),
        Row("T3", ("--task", "T3"), "gt", 30),
        Row("T4", ("--task", "T4"), "gt", 30),
        Row("envA-mesh", mesh, "gt", 10),
    ]


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--workers", type=int, default=1, help="trial worker processes")
    parser.add_argument("--out", type=Path, default=Path("reports/table1"))
    parser.add_argument("--rows", default="", help="comma-separated row names (default: all)")
    parser.add_argument("--methods", default=METHODS, help="comma-separated methods")
    parser.add_argument("--max-trials", type=int, default=0, help="cap on every row's count")
    parser.add_argument("--env-a-mesh", type=Path, default=Path("/work/shared/data/env_a"))
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    args, record = common.start(__file__, __doc__, parser)

    wanted = {r.strip() for r in args.rows.split(",") if r.strip()}
    chosen = [r for r in rows(args.env_a_mesh) if not wanted or r.name in wanted]
    if wanted - {r.name for r in chosen}:
        parser.error(f"unknown row(s): {', '.join(sorted(wanted - {r.name for r in chosen}))}")
    env = {**os.environ, "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS", "1")}
    cli = [sys.executable, "-m", "gpnav_cli"]
    folders: list[str] = []
    for row in chosen:
        n = min(row.trials, args.max_trials) if args.max_trials > 0 else row.trials
        out = args.out / row.name
        cmd = [
            *cli,
            "trial",
            *row.where,
            "--localization",
            row.localization,
            "--n",
            str(n),
            "--method",
            args.methods,
            "--workers",
            str(args.workers),
            "--out",
            str(out),
        ]
        suffix = "" if row.localization == "gt" else f"-{row.localization}"
        for m in args.methods.split(","):
            folders.append(str(out) + ("" if m == "gp-rrt" else f"-{m}") + suffix)
        print(" ".join(cmd), flush=True)
        if not args.dry_run and subprocess.run(cmd, env=env).returncode:
            sys.exit(f"table1: {row.name} failed (its error above); the rows before it stand")
    report = [*cli, "report", *folders, "--out", str(args.out / "report")]
    print(" ".join(report), flush=True)
    if args.dry_run:
        return
    if subprocess.run(report, env=env).returncode:
        sys.exit("table1: the report failed (its error above); the trial folders stand")
    with open(args.out / "report" / "tables" / "table_1.csv", newline="") as f:
        header, *cells = list(csv.reader(f))
    record.table("Table I (gpnav report)", header, cells, show=False)
    record.write()


if __name__ == "__main__":
    main()
