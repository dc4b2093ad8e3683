"""Draw the held-out crossings of ``gpnav.simulation.held_out.CROSSINGS`` by their seeded rule.

Run:  python benchmarks/draw_crossings.py [--seeds 0 1 2 3]
prints, for each kind and terrain seed, the crossing as ``CROSSINGS`` holds it and its oracle
length; records nothing.

The rule, for kind ``k`` (its index in ``KINDS``) and terrain seed ``s``, with
``numpy.random.default_rng([2027, k, s])``: the oracle's safety map (``safety_map``, default
``RobotProfile``, 0.2 m); the cells of its largest safe region at least 2.5 m from every unsafe
cell; then, until one passes, a start among them and a goal among those 15-25 m from it, both
rounded to 0.1 m, which passes when both rounded points still lie on such cells and the oracle's
safe path between them is at least 1.05 times the straight line (in the plane).
"""

from __future__ import annotations

import tempfile

import common
import numpy as np
from scipy import ndimage

from gpnav.config import RobotProfile
from gpnav.evaluation.oracle import OraclePath, safe_path, safety_map
from gpnav.simulation.held_out import KINDS, held_out_terrain
from gpnav.simulation.terrain import Terrain

RULE_SEED = 2027
CLEARANCE_M = 2.5
DISTANCE_M = (15.0, 25.0)
DETOUR = 1.05
ATTEMPTS = 500

Crossing = tuple[tuple[float, float], tuple[float, float], OraclePath]


def clear_cells(terrain: Terrain) -> tuple[np.ndarray, object]:
    """The oracle's safety map and the mask of its largest safe region's cells at least
    ``CLEARANCE_M`` from every unsafe cell."""
    safety = safety_map(terrain, RobotProfile())
    labels, count = ndimage.label(safety.safe)
    sizes = np.bincount(labels.ravel(), minlength=count + 1)
    sizes[0] = 0
    largest = labels == int(np.argmax(sizes))
    clearance = ndimage.distance_transform_edt(safety.safe) * safety.geometry.resolution_m
    return largest & (clearance >= CLEARANCE_M), safety


def draw(terrain: Terrain, kind_index: int, seed: int) -> Crossing:
    """The first pair that the rule (module docstring) accepts on ``terrain``."""
    rng = np.random.default_rng([RULE_SEED, kind_index, seed])
    clear, safety = clear_cells(terrain)
    xs, ys = safety.geometry.cell_centres()
    points = np.stack([xs[clear], ys[clear]], axis=-1)
    for _ in range(ATTEMPTS):
        start = points[rng.integers(len(points))]
        distance = np.linalg.norm(points - start, axis=1)
        far = np.flatnonzero((distance >= DISTANCE_M[0]) & (distance <= DISTANCE_M[1]))
        if len(far) == 0:
            continue
        goal = points[far[rng.integers(len(far))]]
        ends = np.round(np.stack([start, goal]), 1)
        rc = safety.geometry.world_to_cell(ends)
        if not clear[rc[:, 0], rc[:, 1]].all():
            continue
        s, g = (float(ends[0, 0]), float(ends[0, 1])), (float(ends[1, 0]), float(ends[1, 1]))
        path = safe_path(safety, terrain, s, g)
        if path is not None and path.planar_length_m >= DETOUR * np.hypot(*(ends[1] - ends[0])):
            return s, g, path
    raise RuntimeError(f"no crossing on {terrain.name} in {ATTEMPTS} attempts")


def main() -> None:
    parser = common.parser(__doc__, record=False)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3])
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        for k, kind in enumerate(KINDS):
            for seed in args.seeds:
                start, goal, path = draw(held_out_terrain(kind, seed, folder), k, seed)
                straight = np.hypot(goal[0] - start[0], goal[1] - start[1])
                print(
                    f'    "{kind}-{seed}": ("{kind}", {seed}, {start}, {goal}),'
                    f"  # oracle {path.length_m:.1f} m, straight {straight:.1f} m",
                    flush=True,
                )


if __name__ == "__main__":
    main()
