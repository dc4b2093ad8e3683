"""Oracle and terrain timings: build environments A and B, the safety map and the oracle path of
each task T1-T4, and load the real Environment A mesh folder when ../shared is present.

Run: python benchmarks/bench_oracle.py [--repeats 5]   (prints medians, one thread)
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

import common

from gpnav.config import RobotProfile, merge
from gpnav.evaluation.oracle import oracle_path, safety_map
from gpnav.simulation import environments
from gpnav.simulation.environments import ENV_PRESETS, TASKS, environment
from gpnav.simulation.loaders import load_terrain

ENV_A_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "env_a"


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    args, record = common.start(__file__, __doc__, parser)

    def build(name: str) -> None:
        environments._environment.cache_clear()
        environment(name)

    rows = []
    for name in ("A", "B"):
        t = common.timed(lambda n=name: build(n), args.repeats)
        shape = " x ".join(map(str, environment(name).heights.shape))
        rows.append([name, shape, *(round(x * 1e3) for x in (t.median_s, t.min_s, t.max_s))])
    record.table(
        f"environment build (median, min, max of {args.repeats})",
        ["env", "raster", "median ms", "min ms", "max ms"],
        rows,
    )
    rows = []
    for t in TASKS.values():
        terrain = environment(t.env)
        robot = merge(RobotProfile(), ENV_PRESETS[t.env]["robot"])
        s_map = common.timed(partial(safety_map, terrain, robot), args.repeats).median_s
        run = partial(oracle_path, terrain, t.start_xy, t.goal_xy, robot)
        s_path = common.timed(run, args.repeats).median_s
        path = run()
        rows.append(
            [
                t.name,
                t.env,
                round(s_map * 1e3),
                round(s_path * 1e3),
                round(path.length_m, 2),
                round(t.straight_length_m, 2),
            ]
        )
    record.table(
        f"safety map and oracle path per task (median of {args.repeats})",
        ["task", "env", "safety map ms", "oracle_path ms (incl. map)", "oracle m", "straight m"],
        rows,
    )
    if ENV_A_DIR.is_dir():
        s = common.timed(lambda: load_terrain(ENV_A_DIR), args.repeats).median_s
        record.note(f"load_terrain(real env A folder) at 0.1 m: {s * 1e3:.0f} ms")
    record.write()


if __name__ == "__main__":
    main()
