"""Closed-loop gp-rrt trials past pits, a ditch and a cliff: how many tip over or enter a drop.

    python benchmarks/bench_pits.py [--set fair|older|all] [--seeds 3] [--workers 2]
                                    [--config FILE]

Terrains: ``gpnav.simulation.rugged.pits_terrain`` (rolling ground, three pits 3-7 m deep, a
ditch 1.2 m wide and 2 m deep across y = -6 m for x < 4 m, a 4 m cliff at x = 9 m).

- ``fair``: 17 crossings of terrain seeds 3-10, each the straight line through a pit's centre at
  a random angle, start and goal 4.5-7 m from it and 2.5 m clear of every pit, the ditch and the
  cliff (drawn once with ``numpy.random.default_rng(123)``; several lines also cross the ditch);
- ``older``: the crossings of the earlier pit benchmarks (seeds 0-6), two of which end 0.1-0.2 m
  from a pit's rim beside the cliff and one beyond the cliff (no safe way to those goals).

Each crossing runs ``--seeds`` trials (seeds 0 .. n-1) with the default configuration (or
``--config``) on ``--workers`` processes. Printed: each trial's end reason and the lowest true
ground under the robot (below -0.8 m: it entered a drop), then per crossing and in all the
trials that tipped or entered a drop ("bad") and those that reached the goal.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import common

FAIR = {
    "f0": (3, (-7.4, -12.4), (-6.4, -2.9)),
    "f1": (3, (2.1, 10.0), (-2.2, 1.0)),
    "f2": (4, (-2.2, -1.1), (-5.4, -11.0)),
    "f3": (4, (-11.8, 1.9), (-2.0, -0.7)),
    "f4": (5, (-11.1, -2.8), (-4.7, 5.3)),
    "f5": (6, (2.4, 11.6), (-8.9, 3.5)),
    "f6": (7, (1.8, -2.4), (1.4, -11.8)),
    "f7": (7, (2.6, 11.7), (0.7, 1.5)),
    "f8": (7, (-3.9, 6.4), (-10.8, -1.6)),
    "f9": (8, (-0.0, 6.7), (-10.1, 9.1)),
    "f10": (8, (-2.0, -9.4), (-0.6, 1.3)),
    "f11": (8, (2.9, -2.4), (4.2, -11.3)),
    "f12": (9, (-11.2, -1.1), (-0.2, -0.2)),
    "f13": (9, (-1.3, -11.0), (2.5, 2.2)),
    "f14": (9, (-4.2, -12.3), (-1.0, -0.6)),
    "f15": (10, (2.0, 1.5), (4.9, -10.8)),
    "f16": (10, (-1.1, 2.4), (-10.8, 9.5)),
}
OLDER = {
    "p0": (0, (-11.0, -4.0), (7.5, 0.0)),
    "p1": (1, (-9.0, 4.0), (6.0, 4.0)),
    "p2": (2, (-10.0, 1.0), (8.0, 1.0)),
    "p3a": (3, (-10.0, -1.0), (8.0, -1.0)),
    "p3b": (3, (-6.0, 5.5), (6.0, 5.5)),
    "p3c": (3, (4.0, 4.0), (12.0, 4.0)),  # the goal lies beyond the cliff
    "p4": (4, (-11.0, 0.5), (8.0, 0.4)),
    "p5": (5, (-11.0, 1.0), (8.3, 0.2)),  # the goal 0.1 m from a pit's rim, 0.7 m from the cliff
    "p6": (6, (-8.0, -3.4), (8.4, -3.4)),  # the goal 0.15 m from a pit's rim
}


def _trial(job: tuple[str, int, int, tuple, tuple, str]) -> tuple[str, int, str, float]:
    from gpnav.config import GpnavConfig, load_config
    from gpnav.evaluation.trial import run_trial
    from gpnav.simulation.rugged import pits_terrain

    common.limit_threads(1)
    name, seed, terrain_seed, start, goal, config = job
    cfg = load_config(Path(config)) if config else GpnavConfig()
    terrain = pits_terrain(seed=terrain_seed)
    result = run_trial(terrain, start, goal, cfg, seed)
    lowest = float(terrain.height(result.trajectory["x"], result.trajectory["y"]).min())
    return name, seed, result.row["end_reason"], lowest


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--set", choices=("fair", "older", "all"), default="all")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", default="", help="YAML or TOML configuration")
    args, record = common.start(__file__, __doc__, parser)
    crossings = {"fair": FAIR, "older": OLDER, "all": {**FAIR, **OLDER}}[args.set]
    jobs = [
        (name, seed, t, s, g, args.config)
        for name, (t, s, g) in crossings.items()
        for seed in range(args.seeds)
    ]
    results: dict[str, list[tuple[str, float]]] = {}
    with common.Stopwatch() as watch, ProcessPoolExecutor(args.workers) as pool:
        for name, seed, reason, lowest in pool.map(_trial, jobs):
            results.setdefault(name, []).append((reason, lowest))
            print(f"{name:4s} seed {seed}  {reason:10s} lowest ground {lowest:6.2f} m", flush=True)
    rows = []
    for name, ends in results.items():
        bad = sum(r == "tipped" or z < -0.8 for r, z in ends)
        lowest = round(min(z for _, z in ends), 2)
        rows.append([name, crossings[name][0], ", ".join(r for r, _ in ends), lowest, bad])
    record.table(
        f"per crossing: end reasons of seeds 0-{args.seeds - 1}, lowest true ground under the "
        "robot (m; below -0.8 m it entered a drop), trials that tipped or entered a drop",
        ["crossing", "terrain seed", "ends", "lowest m", "tipped or in a drop"],
        rows,
    )
    bad = sum(row[-1] for row in rows)
    goal = sum(r == "goal" for ends in results.values() for r, _ in ends)
    fair = [n for n in results if n in FAIR]
    fair_goal = sum(r == "goal" for n in fair for r, _ in results[n])
    record.table(
        "all trials",
        ["trials", "tipped or in a drop", "goal", "fair crossings' trials at the goal", "wall s"],
        [[len(jobs), bad, goal, f"{fair_goal} of {len(fair) * args.seeds}", round(watch.s)]],
    )
    record.write()


if __name__ == "__main__":
    main()
