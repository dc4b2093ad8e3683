"""Oracle and terrain timings: build environments A and B, the safety map and the oracle path of
each task T1-T4, and load the real Environment A mesh folder when ../shared is present.

Run: python benchmarks/bench_oracle.py [--repeats 5]   (prints medians, one thread)
"""

from __future__ import annotations

import argparse
import statistics
import time
from functools import partial
from pathlib import Path

from gpnav.config import RobotProfile, merge
from gpnav.evaluation.oracle import oracle_path, safety_map
from gpnav.simulation import environments
from gpnav.simulation.environments import ENV_PRESETS, TASKS, environment
from gpnav.simulation.loaders import load_terrain

ENV_A_DIR = Path(__file__).resolve().parents[2] / "shared" / "data" / "env_a"


def median_s(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()

    def build(name: str) -> None:
        environments._environment.cache_clear()
        environment(name)

    for name in ("A", "B"):
        s = median_s(lambda n=name: build(n), args.repeats)
        print(
            f"environment {name}: {environment(name).heights.shape} raster, build {s * 1e3:.0f} ms"
        )
    for t in TASKS.values():
        terrain = environment(t.env)
        robot = merge(RobotProfile(), ENV_PRESETS[t.env]["robot"])
        s_map = median_s(partial(safety_map, terrain, robot), args.repeats)
        run = partial(oracle_path, terrain, t.start_xy, t.goal_xy, robot)
        s_path = median_s(run, args.repeats)
        path = run()
        print(
            f"{t.name} (env {t.env}): safety map {s_map * 1e3:.0f} ms,"
            f" oracle_path {s_path * 1e3:.0f} ms (incl. map);"
            f" oracle {path.length_m:.2f} m vs straight {t.straight_length_m:.2f} m"
        )
    if ENV_A_DIR.is_dir():
        s = median_s(lambda: load_terrain(ENV_A_DIR), args.repeats)
        print(f"load_terrain(real env A folder) at 0.1 m: {s * 1e3:.0f} ms")


if __name__ == "__main__":
    main()
