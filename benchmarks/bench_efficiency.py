"""Path efficiency of closed-loop gp-rrt trials on held-out terrains and past pits: driven path
over the oracle's shortest safe path, and how many trials tip over or enter a drop.

    python benchmarks/bench_efficiency.py [--kinds crests corridor pit-field mesh pits]
                                          [--seeds 3] [--workers 2] [--config FILE]

Crossings: the 16 of ``gpnav.simulation.held_out.CROSSINGS`` (crests, corridors between
trenches, pit fields, a smooth mesh with impassable hills; none tuned on, fixed before any trial
ran on them) and the 17 fair pit crossings of ``bench_pits.FAIR`` (kind ``pits``). Each runs
``--seeds`` trials (seeds 0 .. n-1) of gp-rrt with the default configuration (or ``--config``)
on ``--workers`` processes; the oracle's planned length (``oracle_path(...).length_m``, the
configuration's robot) is computed once a crossing.

A trial is *in a drop* when the lowest true ground under its trajectory lies more than 0.8 m
below the lowest ground of the oracle's safe region that holds the start: bench_pits' rule
(0.8 m below ground that stays near 0 m) made relative, so that rolling ground and hills do not
count while any pit, trench, ditch or cliff floor does (on every terrain here such a floor lies
at least 1.5 m below its rim, and the rolling ground's lows lie in that safe region).

Printed: each trial's end, lowest ground and driven path; per crossing the end reasons, the
lowest ground and the drop limit, trials that tipped or entered a drop, the goals, the mean
driven path of the trials that reached the goal safely (``path_length``), the oracle's length
and their ratio; per kind and in all the trials, the bad ones, the goals and the mean ratio over
the safe goals' trials.
"""

from __future__ import annotations

import os
import tempfile
from concurrent.futures import ProcessPoolExecutor
from functools import cache
from pathlib import Path

import common
import numpy as np
from bench_pits import FAIR
from scipy import ndimage

from gpnav.config import GpnavConfig, load_config
from gpnav.evaluation.oracle import safe_path, safety_map
from gpnav.simulation.held_out import CROSSINGS, KINDS, held_out_terrain
from gpnav.simulation.rugged import pits_terrain
from gpnav.simulation.terrain import Terrain

DROP_M = 0.8
ALL_KINDS = (*KINDS, "pits")
# name: (kind, terrain seed, start, goal)
ALL_CROSSINGS = {
    **CROSSINGS,
    **{name: ("pits", seed, start, goal) for name, (seed, start, goal) in FAIR.items()},
}


@cache
def _terrain(kind: str, seed: int, folder: str) -> Terrain:
    """The crossing's terrain, once a process (a mesh is written to this process's own folder)."""
    if kind == "pits":
        return pits_terrain(seed=seed)
    return held_out_terrain(kind, seed, Path(folder) / str(os.getpid()))


def _config(path: str) -> GpnavConfig:
    return load_config(Path(path)) if path else GpnavConfig()


def _oracle(job: tuple[str, str, int, tuple, tuple, str, str]) -> tuple[str, float, float]:
    """A crossing's oracle length (m) and drop limit (m), the lowest ground of the safe region
    holding the start less ``DROP_M``."""
    common.limit_threads(1)
    name, kind, terrain_seed, start, goal, config, folder = job
    terrain = _terrain(kind, terrain_seed, folder)
    safety = safety_map(terrain, _config(config).robot)
    path = safe_path(safety, terrain, start, goal)
    labels, _ = ndimage.label(safety.safe)
    r, c = safety.geometry.world_to_cell(np.asarray(start, float))
    floor = float(safety.heights[labels == labels[r, c]].min())
    return name, path.length_m if path else float("nan"), floor - DROP_M


def _trial(
    job: tuple[str, int, str, int, tuple, tuple, str, str],
) -> tuple[str, int, str, float, float]:
    from gpnav.evaluation.trial import run_trial

    common.limit_threads(1)
    name, seed, kind, terrain_seed, start, goal, config, folder = job
    terrain = _terrain(kind, terrain_seed, folder)
    result = run_trial(terrain, start, goal, _config(config), seed)
    lowest = float(terrain.height(result.trajectory["x"], result.trajectory["y"]).min())
    return name, seed, result.row["end_reason"], lowest, float(result.row["path_length"])


def _mean(values: list[float], digits: int) -> float | None:
    return round(float(np.mean(values)), digits) if values else None


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--kinds", nargs="+", choices=ALL_KINDS, default=list(ALL_KINDS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", default="", help="YAML or TOML configuration")
    args, record = common.start(__file__, __doc__, parser)
    crossings = {n: c for n, c in ALL_CROSSINGS.items() if c[0] in args.kinds}
    with (
        tempfile.TemporaryDirectory() as folder,
        common.Stopwatch() as watch,
        ProcessPoolExecutor(args.workers) as pool,
    ):
        oracle_jobs = [(n, *c, args.config, folder) for n, c in crossings.items()]
        oracle = {n: (length, limit) for n, length, limit in pool.map(_oracle, oracle_jobs)}
        jobs = [
            (n, seed, *c, args.config, folder)
            for n, c in crossings.items()
            for seed in range(args.seeds)
        ]
        trials: dict[str, list[tuple[str, float, float]]] = {n: [] for n in crossings}
        for name, seed, reason, lowest, driven in pool.map(_trial, jobs):
            trials[name].append((reason, lowest, driven))
            print(
                f"{name:12s} seed {seed}  {reason:10s} lowest ground {lowest:6.2f} m"
                f" (limit {oracle[name][1]:6.2f})  driven {driven:6.1f} m",
                flush=True,
            )
    rows, ratios = [], {}
    for name, ends in trials.items():
        kind, terrain_seed = crossings[name][:2]
        length, limit = oracle[name]
        bad = [r == "tipped" or z < limit for r, z, _ in ends]
        driven = [d for (r, _, d), b in zip(ends, bad, strict=True) if r == "goal" and not b]
        ratios[name] = [d / length for d in driven]
        mean_driven = _mean(driven, 1)
        rows.append(
            [
                name,
                kind,
                terrain_seed,
                ", ".join(r for r, _, _ in ends),
                round(min(z for _, z, _ in ends), 2),
                round(limit, 2),
                sum(bad),
                sum(r == "goal" for r, _, _ in ends),
                mean_driven,
                round(length, 1),
                round(mean_driven / length, 2) if mean_driven else None,
            ]
        )
    record.table(
        f"per crossing: end reasons of seeds 0-{args.seeds - 1}, lowest true ground under the "
        "robot and the drop limit (m), trials that tipped or entered a drop, goals, mean driven "
        "path of the safe goals (m), the oracle's planned length (m), their ratio",
        [
            "crossing",
            "kind",
            "terrain seed",
            "ends",
            "lowest m",
            "drop limit m",
            "tipped or in a drop",
            "goals",
            "driven m",
            "oracle m",
            "ratio",
        ],
        rows,
    )
    groups = {kind: [row for row in rows if row[1] == kind] for kind in args.kinds}
    record.table(
        "per kind and in all: trials, tipped or in a drop, goals, mean ratio of driven path to "
        "the oracle's over the trials that reached the goal safely",
        ["kind", "crossings", "trials", "tipped or in a drop", "goals", "mean ratio"],
        [
            [
                kind,
                len(group),
                len(group) * args.seeds,
                sum(row[6] for row in group),
                sum(row[7] for row in group),
                _mean([r for row in group for r in ratios[row[0]]], 2),
            ]
            for kind, group in [*groups.items(), ("all", rows)]
        ],
    )
    record.note(f"{len(jobs)} trials on {args.workers} workers: {round(watch.s)} s wall")
    record.write()


if __name__ == "__main__":
    main()
