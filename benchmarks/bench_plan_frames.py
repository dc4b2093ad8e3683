"""Map + plan every frame of a 100-frame posed bag: `gpnav plan BAG --frames ::` in one pass.

A VLP-16-like LiDAR (16 beams x 1875 azimuths, cast to 8 m) drives 35 m over the sample
terrain's hills (``gpnav.simulation.sample.sample_height``, extended to 60 m x 60 m), turning as it
goes; its scans, Imu and Odometry are written as a ROS1 bag.
Then, side by side on the same bag:

- one pass: ``plan_frames(bag)``: read the bag once, map each frame and plan on it right away;
- two passes: ``map_input(bag)`` (as `gpnav map`), then ``plan_frames(map folder)``;
- resume: ``plan_frames(bag)`` again into the one-pass folder (nothing left to do).

A warm-up maps two frames first (imports, first calls). The goal is fixed in the world, 10 m
past the end of the drive. Per-frame times are the pipeline's own (map:
``LocalMap.timings_s['total']``, plan: ``PlanResult.time_s``); wall times
include reading the bag and writing every file. Run:

    python benchmarks/bench_plan_frames.py [--frames 100]
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import common
import numpy as np

from gpnav.config import GpnavConfig, LidarConfig
from gpnav.grid import GridGeometry
from gpnav.ingest.scan import Scan
from gpnav.ingest.writers import write_bag
from gpnav.runs.map_run import map_input
from gpnav.runs.plan_frames import plan_frames
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.sample import sample_height
from gpnav.simulation.terrain import Terrain

STAMP0_NS = 1_700_000_000_000_000_000


def drive(count: int) -> tuple[list[Scan], np.ndarray]:
    """``count`` posed scans along a gently turning 35 m drive, and a goal past its end."""
    terrain = Terrain.from_function(sample_height, GridGeometry.centred(60.0, 60.0, 0.1), "hills")
    lidar = Lidar(LidarConfig(max_range_m=8.0))
    scans = []
    s = np.linspace(0.0, 35.0, count)
    x, y = s - 17.0, 4.0 * np.sin(s / 8.0)
    yaw = np.arctan2(np.gradient(y), np.gradient(x))
    for i in range(count):
        roll, pitch = 0.04 * np.sin(i), -0.05 + 0.03 * np.cos(i)
        scan = lidar.scan_at(
            terrain,
            float(x[i]),
            float(y[i]),
            0.6,
            roll,
            pitch,
            float(yaw[i]),
            index=i,
            stamp_ns=STAMP0_NS + i * 100_000_000,
        )
        scan.points = scan.points.astype(np.float32).astype(np.float64)
        scans.append(scan)
    heading = np.array([np.cos(yaw[-1]), np.sin(yaw[-1])])
    return scans, np.array([x[-1], y[-1]]) + 10.0 * heading


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--frames", type=int, default=100)
    args, record = common.start(__file__, __doc__, parser)
    cfg = GpnavConfig()
    with tempfile.TemporaryDirectory() as tmp:
        with common.Stopwatch() as cast:
            scans, goal = drive(args.frames)
            bag = write_bag(Path(tmp) / "drive.bag", scans)
        record.note(f"{args.frames} scans cast and written in {cast.s:.1f} s; goal {goal}")

        map_input(
            bag, Path(tmp) / "warm-up", cfg, frames=range(0, 2), figures=False
        )  # imports, JIT

        with common.Stopwatch() as wall_one:
            one = plan_frames(bag, tuple(goal), cfg, out_dir=Path(tmp) / "one")

        with common.Stopwatch() as wall_two:
            with common.Stopwatch() as wall_two_map:
                map_input(bag, Path(tmp) / "two", cfg, figures=False)
            two = plan_frames(Path(tmp) / "two", tuple(goal), cfg)

        with common.Stopwatch() as wall_again:
            again = plan_frames(bag, tuple(goal), cfg, out_dir=Path(tmp) / "one")

    n = args.frames
    outcomes: dict[str, int] = {}
    for f in one.frames:
        outcomes[f.outcome] = outcomes.get(f.outcome, 0) + 1
    record.note(f"outcomes (one pass): {outcomes}; no path in frames {one.no_path}")
    same = [
        a.outcome == b.outcome and a.tree_size == b.tree_size
        for a, b in zip(one.frames, two.frames, strict=True)
    ]
    record.note(f"two-pass plans with the same outcome and tree size: {sum(same)}/{n}")
    record.table(
        "per frame (one pass)",
        ["step", "median ms", "p95 ms"],
        [
            [
                label,
                round(one.times_s[name]["median_s"] * 1e3, 1),
                round(one.times_s[name]["p95_s"] * 1e3, 1),
            ]
            for name, label in (("map", "map"), ("plan", "plan"), ("map_plus_plan", "map + plan"))
        ],
    )
    record.table(
        f"runs over the same {n}-frame bag",
        ["run", "wall s", "per frame ms"],
        [
            [label, round(watch.s, 1), round(watch.s / n * 1e3)]
            for label, watch in (
                ("one pass: map + plan", wall_one),
                ("two passes: map, then plan", wall_two),
                ("(of which the map pass)", wall_two_map),
                ("resume, nothing left", wall_again),
            )
        ],
    )
    record.note(f"resume wrote {len(again.written)} plans, kept {len(again.skipped)}")
    record.write()


if __name__ == "__main__":
    main()
