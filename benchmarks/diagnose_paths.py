"""Where the extra metres of gp-rrt trials go: what each plan's map put in the way to the goal.

    python benchmarks/diagnose_paths.py [--tasks T2 T3 T4] [--seeds 10] [--workers 2]
                                        [--config FILE]

Runs gp-rrt trials of env B's tasks (the --env preset, then ``--config``) and keeps each plan's
local map in the worker. For every plan, the straight way towards the goal in that map (from
0.5 m out to the goal, or to where the ray leaves the map's circle) is walked at 0.1 m; its first
cell with tau > tau_crit is what turned the plan aside, by the map layer that blocked it:

- ``unseen``: unseen ground (``preprocess.unseen_gap_m``) or the cell round it;
- ``drop``: within the robot's reach of a drop (a step down the map found or remembered);
- ``uncertain``: the uncertainty mask (sigma > sigma_crit);
- ``features``: slope, flatness or step height;

and whether the true terrain is unsafe there (the oracle's safety map): a *false* block turned
the robot aside on ground it could have driven. ``clear``: nothing in the way.

Per trial: driven path, the oracle's planned length and the excess; metres driven backwards
(back-ups) and metres driven while the goal grew farther (turning back, sampled every 0.5 s);
plans and looks; the plans per first block. Per task: the same summed, and the excess of the
trials whose plans met no false block against those whose plans did.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from functools import cache
from pathlib import Path

import common
import numpy as np

CAUSES = ("clear", "true", "unseen", "drop", "uncertain", "features")


def _first_block(local_map, goal_map, cfg, safety, pose) -> str:
    """What first blocks the straight way to the goal in ``local_map`` (module docstring)."""
    from scipy import ndimage

    from gpnav.grid import map_to_world_xy

    g = local_map.geometry
    radius = g.width * g.resolution_m / 2
    distance = min(float(np.hypot(*goal_map)), radius - 0.1)
    if distance <= 0.5:
        return "clear"
    direction = np.asarray(goal_map, float) / float(np.hypot(*goal_map))
    xy = direction[None] * np.arange(0.5, distance, 0.1)[:, None]
    rc = g.world_to_cell(xy)
    blocked = local_map["traversability"][rc[:, 0], rc[:, 1]] > cfg.planner.tau_crit
    if not blocked.any():
        return "clear"
    first = int(np.argmax(blocked))
    r, c = rc[first]
    if safety is not None and not bool(safety.is_safe_xy(map_to_world_xy(xy[first], pose))):
        return "true"
    unseen = ndimage.binary_dilation(local_map["unseen"] > 0.5, np.ones((3, 3), bool))
    if unseen[r, c]:
        return "unseen"
    drop = local_map["drop"] > 0.5
    if drop.any():
        reach_m = 0.5 * math.hypot(cfg.robot.length_m, cfg.robot.width_m) + g.resolution_m
        to_drop = ndimage.distance_transform_edt(~drop) * g.resolution_m
        if to_drop[r, c] <= reach_m + 1e-9:
            return "drop"
    if math.sqrt(max(float(local_map["variance"][r, c]), 0.0)) > local_map.sigma_crit_m:
        return "uncertain"
    return "features"


@cache
def _scenario(name: str, config: str):
    """A task's terrain, configuration, true safety map and oracle length (m), once a process."""
    from gpnav.evaluation.oracle import safe_path, safety_map
    from gpnav.evaluation.scenario import preset_config
    from gpnav.simulation.environments import environment, task

    spec = task(name)
    terrain = environment(spec.env)
    cfg = preset_config(spec.env, Path(config) if config else None, None)
    safety = safety_map(terrain, cfg.robot)
    oracle = safe_path(safety, terrain, spec.start_xy, spec.goal_xy)
    return spec, terrain, cfg, safety, float(oracle.length_m) if oracle is not None else math.nan


def _trial(job: tuple[str, int, str]) -> dict:
    from gpnav.evaluation import methods
    from gpnav.evaluation.trial import run_trial

    common.limit_threads(1)
    name, seed, config = job
    spec, terrain, cfg, safety, oracle_m = _scenario(name, config)
    causes: list[str] = []

    class Diagnosed(methods.GpRrtMethod):
        def look(self, scan, goal_xy_map, plan_seed, path_xy_map):
            step = super().look(scan, goal_xy_map, plan_seed, path_xy_map)
            if step.plan is not None and step.local_map is not None:
                causes.append(_first_block(step.local_map, goal_xy_map, cfg, safety, scan.pose))
            return step

    methods.METHODS["gp-rrt-diagnosed"] = Diagnosed
    result = run_trial(terrain, spec.start_xy, spec.goal_xy, cfg, seed, "gp-rrt-diagnosed")
    tr = result.trajectory
    x, y, v = (np.asarray(tr[k], float) for k in ("x", "y", "v"))
    ds = np.hypot(np.diff(x), np.diff(y))
    backwards = float(ds[v[1:] < -0.05].sum())
    every = max(int(round(0.5 * cfg.controller.rate_hz)), 1)
    to_goal = np.hypot(x[::every] - spec.goal_xy[0], y[::every] - spec.goal_xy[1])
    xs, ys = x[::every], y[::every]
    moved = np.hypot(np.diff(xs), np.diff(ys))
    turning_back = float(moved[np.diff(to_goal) > 0].sum())
    row = result.row
    return {
        "task": name,
        "seed": seed,
        "end": row["end_reason"],
        "path_m": float(row["path_length"]),
        "oracle_m": oracle_m,
        "backwards_m": backwards,
        "turning_back_m": turning_back,
        "plans": int(row["plans"]),
        "looks": int(row["looks"]),
        "causes": {c: causes.count(c) for c in CAUSES},
    }


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--tasks", nargs="+", default=["T2", "T3", "T4"])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--config", default="", help="YAML or TOML configuration")
    args, record = common.start(__file__, __doc__, parser)
    jobs = [(t, s, args.config) for t in args.tasks for s in range(args.seeds)]
    with common.Stopwatch() as watch, ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(_trial, jobs))
    rows = []
    for r in results:
        excess = r["path_m"] - r["oracle_m"] if r["end"] == "goal" else math.nan
        rows.append(
            [r["task"], r["seed"], r["end"], round(r["path_m"], 1), round(r["oracle_m"], 1)]
            + [round(excess, 1), round(r["backwards_m"], 1), round(r["turning_back_m"], 1)]
            + [r["plans"], r["looks"]]
            + [r["causes"][c] for c in CAUSES]
        )
        print(rows[-1], flush=True)
    columns = ["task", "seed", "end", "path m", "oracle m", "excess m", "backwards m"]
    columns += ["turning back m", "plans", "looks", *(f"{c} plans" for c in CAUSES)]
    record.table(
        "per trial: driven path, the oracle's planned length, the excess (goals only), metres "
        "driven backwards and while the goal grew farther, plans and looks, plans by what first "
        "blocked the straight way to the goal (true: unsafe on the true terrain; the rest: safe "
        "ground blocked by that layer)",
        columns,
        rows,
    )
    summary = []
    for name in args.tasks:
        mine = [r for r in results if r["task"] == name]
        goals = [r for r in mine if r["end"] == "goal"]
        false_free = [r for r in goals if not any(r["causes"][c] for c in CAUSES[2:])]
        false_met = [r for r in goals if any(r["causes"][c] for c in CAUSES[2:])]

        def mean_excess(rs: list[dict]) -> float:
            return (
                round(float(np.mean([r["path_m"] - r["oracle_m"] for r in rs])), 1)
                if rs
                else math.nan
            )

        totals = {c: sum(r["causes"][c] for r in mine) for c in CAUSES}
        summary.append(
            [name, len(mine), len(goals), mean_excess(goals)]
            + [round(float(np.mean([r["backwards_m"] for r in mine])), 1)]
            + [round(float(np.mean([r["turning_back_m"] for r in mine])), 1)]
            + [
                f"{len(false_free)}: {mean_excess(false_free)}",
                f"{len(false_met)}: {mean_excess(false_met)}",
            ]
            + [totals[c] for c in CAUSES]
        )
    record.table(
        "per task: trials, goals, mean excess of the goals (m), mean metres backwards and turning "
        "back, goals whose plans met no false block and those that did (count: mean excess), "
        "plans by first block",
        [
            "task",
            "trials",
            "goals",
            "excess m",
            "backwards m",
            "turning back m",
            "no false block",
            "a false block",
            *(f"{c}" for c in CAUSES),
        ],
        summary,
    )
    record.note(f"wall {watch.s:.0f} s")
    record.write()


if __name__ == "__main__":
    main()
