"""Real-time factor of closed-loop trials, overall and per stage (physics, sensing, map, plan).

    python benchmarks/bench_trial.py [--task T3] [--seeds 3] [--timeout 60] [--physics-hz 240 120]

Runs each seed of the task once per physics rate on one core (torch threads 1) and prints, per
rate, the median over seeds of: simulated seconds, wall seconds, real-time factor (simulated over
wall), and each stage's share of the wall time. The target is a real-time factor of at least 5.
"""

from __future__ import annotations

import argparse
import statistics

import torch


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="T3")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=60.0, help="simulated seconds a trial")
    parser.add_argument("--physics-hz", type=float, nargs="+", default=[240.0, 120.0])
    args = parser.parse_args()
    torch.set_num_threads(1)

    from gpnav.config import GpnavConfig, merge
    from gpnav.evaluation.trial import run_trial
    from gpnav.simulation.environments import ENV_PRESETS, environment, task

    t = task(args.task)
    terrain = environment(t.env)
    print(f"task {t.name} (env {t.env}), {args.seeds} seeds, timeout {args.timeout:g} s simulated")
    header = "physics_hz  sim_s  wall_s   RTF  physics  sensing    map   plan  other  end reasons"
    print(header)
    for hz in args.physics_hz:
        cfg = merge(
            merge(GpnavConfig(), ENV_PRESETS[t.env]),
            {"trial": {"physics_hz": hz, "timeout_s": args.timeout}},
        )
        rows = [
            run_trial(terrain, t.start_xy, t.goal_xy, cfg, seed).row for seed in range(args.seeds)
        ]

        def med(key: str, rows=rows) -> float:
            return statistics.median(float(r[key]) for r in rows)

        wall = med("wall_time_s")
        shares = {
            k: statistics.median(float(r[c]) / float(r["wall_time_s"]) for r in rows)
            for k, c in (
                ("physics", "physics_time_s"),
                ("sensing", "sensing_time_s"),
                ("map", "map_time_total_s"),
                ("plan", "plan_time_total_s"),
            )
        }
        other = 1.0 - sum(shares.values())
        reasons = ",".join(r["end_reason"] for r in rows)
        print(
            f"{hz:10.0f} {med('time_s'):6.1f} {wall:7.1f} {med('real_time_factor'):5.2f}"
            + "".join(f" {shares[k] * 100:7.0f}%" for k in ("physics", "sensing", "map", "plan"))
            + f" {other * 100:5.0f}%  {reasons}"
        )


if __name__ == "__main__":
    main()
