"""Real-time factor of closed-loop trials on one core, overall and per stage, before and after.

    python benchmarks/bench_trial.py [--task T3[,T4]] [--seeds 3] [--timeout S] [--baseline REF]

Variants, run side by side (for each seed, each variant in turn, each in its own process with one
torch thread and ``OMP_NUM_THREADS=1``):

- ``baseline``: the code of git revision REF (``--baseline``, e.g. the commit before a change),
  extracted to a temporary folder; left out without ``--baseline``.
- ``old-settings``: this code with the earlier physics settings (240 Hz, wheels as PyBullet's
  convex hulls) and a new PyBullet world for the trial, as every trial built before.
- ``default``: this code as ``gpnav trial`` runs it: default settings, and the worker's world
  (heightfield) kept from an earlier trial, as every trial after a worker's first finds it.
- ``implicit``: ``default`` with ``trial.implicit_cylinders`` (faster contacts, not the default:
  they stall some turning manoeuvres); with ``--implicit``.

Each process first runs a 2 s warm-up trial (imports, the terrain, and for ``default`` its
heightfield), then the timed trial. Printed per variant: the median over seeds of simulated
seconds, wall seconds, real-time factor (simulated over wall), CPU seconds of the process and the
real-time factor over them (what one core gives when other processes share it), each stage's
wall seconds (physics includes building the world; sensing is the ray casting), everything but
physics (wall minus physics) over physics, the median map step and end reasons; a table per task.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import common

ROOT = Path(__file__).resolve().parents[1]

WORKER = r"""
import json, sys
import torch
torch.set_num_threads(1)
from gpnav.config import GpnavConfig, merge
from gpnav.evaluation.trial import run_trial
from gpnav.simulation.environments import ENV_PRESETS, environment, task
name, seed, timeout, variant = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), sys.argv[4]
t = task(name)
terrain = environment(t.env)
over = {"trial": {"timeout_s": timeout}} if timeout > 0 else {}
if variant == "old-settings":
    over.setdefault("trial", {}).update({"physics_hz": 240.0, "implicit_cylinders": False})
if variant == "implicit":
    over.setdefault("trial", {}).update({"implicit_cylinders": True})
cfg = merge(merge(GpnavConfig(), ENV_PRESETS[t.env]), over)
warm = merge(cfg, {"trial": {"timeout_s": 2.0}})
run_trial(terrain, t.start_xy, t.goal_xy, warm, 1000 + seed)
if variant == "old-settings":
    from gpnav.simulation.world import close_shared_world
    close_shared_world()  # a new world for the timed trial
import time
cpu0 = time.process_time()
row = run_trial(terrain, t.start_xy, t.goal_xy, cfg, seed).row
row["cpu_time_s"] = time.process_time() - cpu0
print("ROW " + json.dumps({k: v for k, v in row.items() if not isinstance(v, bool)}
                          | {"success": bool(row["success"])}))
"""

STAGES = (
    ("physics", "physics_time_s"),
    ("sensing", "sensing_time_s"),
    ("map", "map_time_total_s"),
    ("plan", "plan_time_total_s"),
)


def _extract(ref: str, into: Path) -> Path:
    """The gpnav package of git revision ``ref`` under ``into``."""
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", ref, "gpnav"], capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    return into


def _run(code_root: Path, args: argparse.Namespace, task: str, seed: int, variant: str) -> dict:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(code_root)}
    out = subprocess.run(
        [sys.executable, "-c", WORKER, task, str(seed), str(args.timeout or 0), variant],
        cwd=code_root,
        env=env,
        capture_output=True,
        text=True,
    )
    lines = [x for x in out.stdout.splitlines() if x.startswith("ROW ")]
    if out.returncode != 0 or not lines:
        raise SystemExit(f"{variant} seed {seed} failed:\n{out.stderr[-2000:]}")
    return json.loads(lines[-1][4:])


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--task", default="T3")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=None, help="simulated s (default: config)")
    parser.add_argument("--baseline", default=None, help="git revision of the 'before' code")
    parser.add_argument("--implicit", action="store_true", help="also the 'implicit' variant")
    args, record = common.start(__file__, __doc__, parser)
    variants: list[tuple[str, Path]] = []
    with tempfile.TemporaryDirectory() as tmp:
        if args.baseline:
            variants.append(("baseline", _extract(args.baseline, Path(tmp))))
        variants += [("old-settings", ROOT), ("default", ROOT)]
        if args.implicit:
            variants.append(("implicit", ROOT))
        tasks = [t.strip() for t in args.task.split(",") if t.strip()]
        results = {(t, v): [] for t in tasks for v, _ in variants}
        for task in tasks:
            for seed in range(args.seeds):
                for variant, code in variants:
                    results[task, variant].append(_run(code, args, task, seed, variant))
                    r = results[task, variant][-1]
                    print(
                        f"  {task} seed {seed} {variant:12s} sim {r['time_s']:6.1f} s wall "
                        f"{r['wall_time_s']:6.2f} s RTF {r['real_time_factor']:5.2f} "
                        f"cpu {r['cpu_time_s']:6.2f} s "
                        f"RTF(cpu) {r['time_s'] / r['cpu_time_s']:5.2f} {r['end_reason']}",
                        flush=True,
                    )
    for task in tasks:
        rows = []
        for variant, _ in variants:
            rows_of = results[task, variant]

            def med(key: str, rows: list[dict] = rows_of) -> float:
                return statistics.median(float(r[key]) for r in rows)

            def ratio(r: dict) -> float:  # everything but physics over physics
                return (float(r["wall_time_s"]) - float(r["physics_time_s"])) / float(
                    r["physics_time_s"]
                )

            stages = []
            for _, key in STAGES:
                share = statistics.median(float(r[key]) / float(r["wall_time_s"]) for r in rows_of)
                stages.append(f"{med(key):.2f} ({share * 100:.0f}%)")
            rtf_cpu = statistics.median(
                float(r["time_s"]) / float(r["cpu_time_s"]) for r in rows_of
            )
            rows.append(
                [
                    variant,
                    round(med("time_s"), 1),
                    round(med("wall_time_s"), 2),
                    round(med("real_time_factor"), 2),
                    round(med("cpu_time_s"), 2),
                    round(rtf_cpu, 2),
                    *stages,
                    round(statistics.median(ratio(r) for r in rows_of), 2),
                    round(med("map_time_median_s") * 1e3, 1),
                    ", ".join(r["end_reason"] for r in rows_of),
                ]
            )
        record.table(
            f"task {task}, {args.seeds} seeds, medians; stage seconds (share of wall)",
            [
                "variant",
                "sim s",
                "wall s",
                "RTF",
                "cpu s",
                "RTF cpu",
                *(n for n, _ in STAGES),
                "not physics / physics",
                "map step ms",
                "ends",
            ],
            rows,
        )
    record.write()


if __name__ == "__main__":
    main()
