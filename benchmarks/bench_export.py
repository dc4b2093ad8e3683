"""Export benchmark: ``gpnav export`` of a 1,000-frame map folder, and ``gpnav mosaic`` of it.

A map folder of N frames (default 1,000) of the default 50 x 50 cells is written with gpnav's own
writer (``LocalMap.save``: six float32 layers, pose, stamp, config), the frames 0.3 m apart along
a curving path, with a per-frame plan every 10th frame in ``plans/``. Then, timed:

1. ``export_runs`` of the folder: per frame a GridMap, a foxglove Grid, an OccupancyGrid and a tf,
   plus the Paths; target under 60 s for 1,000 frames.
2. ``mosaic_folder`` of the same folder (fusion and ``mosaic.npz``, no PNG).

Run: ``python benchmarks/bench_export.py`` (``--frames N`` for another size, ``--repeat R`` for
R timed exports: median, min and max).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import common
import numpy as np

from gpnav.atomic import write_json
from gpnav.config import GpnavConfig, to_dict
from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LAYERS, LocalMap
from gpnav.runs.export import export_runs
from gpnav.runs.mosaic import mosaic_folder


def write_map_folder(folder: Path, frames: int, seed: int = 0) -> None:
    rng = np.random.default_rng(seed)
    geometry = GridGeometry.centred(10.0, 10.0, 0.2)
    xs, ys = geometry.cell_centres()
    config = to_dict(GpnavConfig())
    heading = np.cumsum(rng.normal(0.0, 0.05, frames))
    path = np.cumsum(0.3 * np.stack([np.cos(heading), np.sin(heading)], axis=1), axis=0)
    for k in range(frames):
        x, y = path[k]
        pose = np.array([x, y, 0.6, 0.02, -0.03, heading[k]])
        layers = {name: rng.random(geometry.shape, dtype=np.float32) for name in LAYERS}
        layers["elevation"] = (0.3 * np.sin(0.3 * (xs + x)) - 0.6).astype(np.float32)
        layers["variance"] = (0.001 + 0.02 * (xs**2 + ys**2) / 50).astype(np.float32)
        m = LocalMap(geometry, layers, 1_700_000_000 * 10**9 + k * 10**8, k, pose, config=config)
        m.save(folder / "frames" / f"frame_{k:06d}.npz")
        if k % 10 == 0:
            waypoints = [[0.5 * i, 0.1 * i, 0.0] for i in range(8)]
            write_json(
                folder / "plans" / f"frame_{k:06d}.json",
                {"frame": "map", "waypoints": waypoints, "map_frame_index": k},
            )
    write_json(folder / "summary.json", {"frame_count": frames})


def main() -> None:
    parser = common.parser(__doc__)
    parser.add_argument("--frames", type=int, default=1000)
    parser.add_argument("--repeat", type=int, default=1)
    args, record = common.start(__file__, __doc__, parser)
    root = Path(tempfile.mkdtemp(prefix="gpnav-bench-export-"))
    try:
        folder = root / "map-bench"
        with common.Stopwatch() as write:
            write_map_folder(folder, args.frames)
        results = []
        export = common.timed(
            lambda: results.append(export_runs([folder], root / "bag")), args.repeat
        )
        result = results[-1]
        size_mb = result.mcap.stat().st_size / 1e6
        with common.Stopwatch() as mosaic_watch:
            mosaic = mosaic_folder(folder, root / "mosaic", figure=False).mosaic
        h, w = mosaic.geometry.shape
    finally:
        shutil.rmtree(root, ignore_errors=True)
    record.table(
        f"export and mosaic of a {args.frames}-frame map folder (target: export < 60 s for "
        "1,000 frames)",
        ["step", "s", "figures"],
        [
            ["write the folder (not a target)", round(write.s, 1), f"{args.frames} frames"],
            [
                f"gpnav export (median of {args.repeat}; min, max)",
                round(export.median_s, 1),
                f"{result.message_count} messages, {size_mb:.0f} MB, "
                f"{args.frames / export.median_s:.0f} frames/s; "
                f"{export.min_s:.1f}-{export.max_s:.1f} s",
            ],
            [
                "gpnav mosaic (no PNG)",
                round(mosaic_watch.s, 1),
                f"{h} x {w} cells",
            ],
        ],
    )
    record.write()


if __name__ == "__main__":
    main()
