"""Write the seeded test terrains of ``gpnav.simulation.rugged`` as ``.npz`` DEMs for
``gpnav trial --terrain``.

Run:  python benchmarks/make_terrains.py OUT_DIR [--seeds 0 1 2]
writes OUT_DIR/{pits,ridged,dem-like,rough}-SEED.npz (``heights``, ``cell_size``, ``origin``).
"""

from __future__ import annotations

from pathlib import Path

import common
import numpy as np

from gpnav.simulation.rugged import (
    dem_like_terrain,
    pits_terrain,
    ridged_terrain,
    rough_drivable_terrain,
)

KINDS = {
    "pits": pits_terrain,
    "ridged": ridged_terrain,
    "dem-like": dem_like_terrain,
    "rough": rough_drivable_terrain,
}


def main() -> None:
    parser = common.parser(__doc__, record=False)
    parser.add_argument("out", type=Path)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, make in KINDS.items():
        for seed in args.seeds:
            terrain = make(seed)
            path = args.out / f"{name}-{seed}.npz"
            np.savez(
                path,
                heights=terrain.heights,
                cell_size=terrain.geometry.resolution_m,
                origin=np.asarray(terrain.geometry.origin_xy),
            )
            print(path)


if __name__ == "__main__":
    main()
