"""Held-out terrains for judging path efficiency: kinds of ground no planner was tuned on.

Four seeded, deterministic kinds, each 36 m a side at 0.1 m (rasters, like ``rugged``'s), on
gentle ground so that only their obstacles are unsafe for the Husky (critical slope 0.436 rad,
step 0.3 m):

- ``crests_terrain``: rolling ground crossed by steep, narrow crests to drive round;
- ``corridor_terrain``: two rows of deep trenches whose gaps, and the lane between the rows,
  leave corridors about 3 m wide;
- ``pit_field_terrain``: a field of elliptical pits 2-6 m across and 2-5 m deep;
- ``smooth_mesh``: smooth hills with one or two impassable ones, written as a triangle mesh file
  that ``gpnav.simulation.loaders.load_terrain`` reads as it reads a real one.

``CROSSINGS`` holds a start and a goal on each of four seeds of each kind, drawn by the seeded
rule that ``benchmarks/draw_crossings.py`` states and runs (``tests/simulation/test_held_out.py``
checks they still follow it): start and goal 15-25 m apart on the largest safe region, both at
least 2.5 m clear of every cell the oracle finds unsafe (``gpnav.evaluation.oracle.safety_map``
with the default ``RobotProfile``), and the oracle's safe path at least 1.05 times the straight
line, so that each crossing has to get round something. They were committed before any planner
ran on these terrains.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.simulation.environments import mesa
from gpnav.simulation.rugged import band_noise
from gpnav.simulation.terrain import Terrain

SIZE_M = 36.0
RESOLUTION_M = 0.1
MESH_SPACING_M = 0.2  # vertex spacing of the smooth mesh
KINDS = ("crests", "corridor", "pit-field", "mesh")

# name: (kind, terrain seed, start, goal); see the module docstring for how they were drawn.
CROSSINGS: dict[str, tuple[str, int, tuple[float, float], tuple[float, float]]] = {
    "crests-0": ("crests", 0, (-6.3, -5.1), (-7.3, 10.0)),  # oracle 17.1 m, straight 15.1 m
    "crests-1": ("crests", 1, (4.3, -11.1), (7.7, 10.0)),  # oracle 22.9 m, straight 21.4 m
    "crests-2": ("crests", 2, (-7.1, 10.7), (1.9, -11.3)),  # oracle 30.8 m, straight 23.8 m
    "crests-3": ("crests", 3, (8.0, -2.3), (-13.2, -7.5)),  # oracle 26.8 m, straight 21.8 m
    "corridor-0": ("corridor", 0, (3.5, 10.9), (-13.2, -3.5)),  # oracle 24.2 m, straight 22.1 m
    "corridor-1": ("corridor", 1, (-6.5, 8.9), (-1.9, -13.6)),  # oracle 24.2 m, straight 23.0 m
    "corridor-2": ("corridor", 2, (-12.0, 6.3), (7.9, -7.7)),  # oracle 26.8 m, straight 24.3 m
    "corridor-3": ("corridor", 3, (9.5, -3.9), (4.1, 12.8)),  # oracle 19.9 m, straight 17.6 m
    "pit-field-0": ("pit-field", 0, (2.7, 0.9), (-15.2, -14.0)),  # oracle 24.7 m, straight 23.3 m
    "pit-field-1": ("pit-field", 1, (14.4, -10.8), (7.7, 9.7)),  # oracle 22.8 m, straight 21.6 m
    "pit-field-2": ("pit-field", 2, (8.0, -2.7), (-13.3, -3.1)),  # oracle 22.6 m, straight 21.3 m
    "pit-field-3": ("pit-field", 3, (-13.6, -12.1), (-2.5, 2.1)),  # oracle 19.0 m, straight 18.0 m
    "mesh-0": ("mesh", 0, (-3.4, 15.0), (-1.4, -8.0)),  # oracle 25.6 m, straight 23.1 m
    "mesh-1": ("mesh", 1, (-6.0, -5.8), (-6.4, 14.4)),  # oracle 24.1 m, straight 20.2 m
    "mesh-2": ("mesh", 2, (-11.4, 4.4), (11.8, 1.2)),  # oracle 25.0 m, straight 23.4 m
    "mesh-3": ("mesh", 3, (-4.8, 3.8), (10.2, -10.0)),  # oracle 21.7 m, straight 20.4 m
}


def _ground(
    rng: np.random.Generator, shape: tuple[int, int], resolution_m: float, relief_m: float
) -> np.ndarray:
    """Gentle rolling ground: ``relief_m`` of 8 m undulations and 2 cm of 1 m roughness."""
    return relief_m * band_noise(shape, resolution_m, 8.0, rng) + 0.02 * band_noise(
        shape, resolution_m, 1.0, rng
    )


def crests_terrain(seed: int = 0) -> Terrain:
    """Rolling ground (0.2 m relief) crossed by four bent crests 8-14 m long and 1.2-2.2 m high.

    Each crest is a ``mesa`` along a three-vertex polyline (its middle bent up to 2 m aside),
    centred within 8 m of the origin at a random heading, with a top 0.4-1 m wide and flanks of
    45-70 deg, far above the critical slope: it is driven round, never over.
    """
    rng = np.random.default_rng(seed)
    g = GridGeometry.centred(SIZE_M, SIZE_M, RESOLUTION_M)
    xs, ys = g.cell_centres()
    z = _ground(rng, g.shape, RESOLUTION_M, 0.2)
    for _ in range(4):
        centre = rng.uniform(-8.0, 8.0, 2)
        heading = rng.uniform(0.0, np.pi)
        along = np.array([np.cos(heading), np.sin(heading)])
        aside = np.array([-along[1], along[0]])
        half = 0.5 * rng.uniform(8.0, 14.0)
        bend = rng.uniform(-2.0, 2.0)
        vertices = [centre - half * along, centre + bend * aside, centre + half * along]
        height = rng.uniform(1.2, 2.2)
        flank = height / (2.0 * np.tan(rng.uniform(np.radians(45.0), np.radians(70.0))))
        z = z + mesa(xs, ys, [tuple(v) for v in vertices], height, rng.uniform(0.2, 0.5), flank)
    return Terrain(z - np.median(z), g, f"crests-{seed}")


def corridor_terrain(seed: int = 0) -> Terrain:
    """Two parallel rows of trenches (2-3 m wide, 4-7 m long, 1.5-4 m deep, vertical walls)
    across the whole terrain, on ground of 0.1 m relief.

    The rows run at a random heading within 3 m of the origin, 2.8-3.2 m apart (the lane between
    them); within a row the trenches are 2.8-3.2 m apart (the corridors through it), and the two
    rows are staggered at random, so a way across zigzags through gap, lane and gap.
    """
    rng = np.random.default_rng(seed)
    g = GridGeometry.centred(SIZE_M, SIZE_M, RESOLUTION_M)
    xs, ys = g.cell_centres()
    z = _ground(rng, g.shape, RESOLUTION_M, 0.1)
    heading = rng.uniform(0.0, np.pi)
    u = xs * np.cos(heading) + ys * np.sin(heading)
    v = -xs * np.sin(heading) + ys * np.cos(heading)
    lane_m = rng.uniform(2.8, 3.2)
    widths = rng.uniform(2.0, 3.0, 2)
    centre = rng.uniform(-3.0, 3.0)
    offsets = centre + np.array([-1.0, 1.0]) * (0.5 * lane_m + 0.5 * widths)
    reach_m = SIZE_M / np.sqrt(2.0) + 1.0  # the corner's distance from the origin, and a metre
    for offset, width in zip(offsets, widths, strict=True):
        count = int(np.ceil(2.0 * reach_m / 6.8)) + 2  # enough trenches to span the terrain
        lengths = rng.uniform(4.0, 7.0, count)
        gaps = rng.uniform(2.8, 3.2, count)
        depths = rng.uniform(1.5, 4.0, count)
        first = -reach_m - rng.uniform(0.0, lengths[0] + gaps[0])
        edges = first + np.concatenate([[0.0], np.cumsum(lengths + gaps)[:-1]])
        k = np.clip(np.searchsorted(edges, u, side="right") - 1, 0, count - 1)
        inside = (np.abs(v - offset) <= 0.5 * width) & (u >= edges[k]) & (u < edges[k] + lengths[k])
        z = np.where(inside, z - depths[k], z)
    return Terrain(z, g, f"corridor-{seed}")


def pit_field_terrain(seed: int = 0) -> Terrain:
    """Ten elliptical pits (axes 2-6 m, 2-5 m deep, vertical walls) on ground of 0.12 m relief.

    Pits are placed at random within 13 m of the origin along each axis, their bounding circles
    at least 1.5 m apart, so the ground between them stays drivable.
    """
    rng = np.random.default_rng(seed)
    g = GridGeometry.centred(SIZE_M, SIZE_M, RESOLUTION_M)
    xs, ys = g.cell_centres()
    z = _ground(rng, g.shape, RESOLUTION_M, 0.12)
    placed: list[tuple[float, float, float]] = []
    while len(placed) < 10:
        cx, cy = rng.uniform(-13.0, 13.0, 2)
        a, b = rng.uniform(1.0, 3.0, 2)
        heading = rng.uniform(0.0, np.pi)
        depth = rng.uniform(2.0, 5.0)
        radius = max(a, b)
        if any(np.hypot(cx - px, cy - py) < radius + pr + 1.5 for px, py, pr in placed):
            continue
        placed.append((float(cx), float(cy), float(radius)))
        du = (xs - cx) * np.cos(heading) + (ys - cy) * np.sin(heading)
        dv = -(xs - cx) * np.sin(heading) + (ys - cy) * np.cos(heading)
        z = np.where((du / a) ** 2 + (dv / b) ** 2 <= 1.0, z - depth, z)
    return Terrain(z, g, f"pit-field-{seed}")


def _smooth_surface(seed: int = 0) -> Terrain:
    """The smooth mesh's surface on its vertex grid (``MESH_SPACING_M``): hills of 0.4 m relief
    (10 m across, slopes well under the critical one) and one or two impassable hills, 2.5-4 m
    high with flat tops 1.5-3 m across and flanks of 50-65 deg, within 6 m of the origin."""
    rng = np.random.default_rng(seed)
    g = GridGeometry.centred(SIZE_M + MESH_SPACING_M, SIZE_M + MESH_SPACING_M, MESH_SPACING_M)
    xs, ys = g.cell_centres()
    z = 0.4 * band_noise(g.shape, MESH_SPACING_M, 10.0, rng)
    for _ in range(int(rng.integers(1, 3))):
        centre = rng.uniform(-6.0, 6.0, 2)
        heading = rng.uniform(0.0, np.pi)
        stretch = rng.uniform(0.0, 3.0) * np.array([np.cos(heading), np.sin(heading)])
        height = rng.uniform(2.5, 4.0)
        flank = height / (2.0 * np.tan(rng.uniform(np.radians(50.0), np.radians(65.0))))
        ends = [tuple(centre - stretch), tuple(centre + stretch)]
        z = z + mesa(xs, ys, ends, height, 0.5 * rng.uniform(1.5, 3.0), flank)
    return Terrain(z - np.median(z), g, f"smooth-mesh-{seed}")


def smooth_mesh(seed: int, path: str | Path) -> Path:
    """Write the smooth surface of ``seed`` as a triangle mesh (two triangles a vertex-grid
    square, z up, metres, centred on the origin) to ``path`` (.ply or .obj, by Open3D); the
    path. ``load_terrain(path)`` rasterises it at 0.1 m as it does environment A's mesh."""
    import open3d as o3d

    surface = _smooth_surface(seed)
    xs, ys = surface.geometry.cell_centres()
    h, w = surface.geometry.shape
    corner = (np.arange(h - 1)[:, None] * w + np.arange(w - 1)[None, :]).ravel()
    triangles = np.concatenate(
        [
            np.stack([corner, corner + 1, corner + w + 1], axis=-1),
            np.stack([corner, corner + w + 1, corner + w], axis=-1),
        ]
    )
    mesh = o3d.geometry.TriangleMesh(
        o3d.utility.Vector3dVector(np.stack([xs, ys, surface.heights], axis=-1).reshape(-1, 3)),
        o3d.utility.Vector3iVector(triangles.astype(np.int32)),
    )
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not o3d.io.write_triangle_mesh(str(path), mesh, write_ascii=False):
        raise OSError(f"Open3D could not write {path}")
    return path


_MAKERS = {"crests": crests_terrain, "corridor": corridor_terrain, "pit-field": pit_field_terrain}


def held_out_terrain(kind: str, seed: int, folder: str | Path) -> Terrain:
    """The terrain of ``kind`` (one of ``KINDS``) and ``seed``; the mesh kind is written to
    ``folder``/smooth-mesh-SEED.ply and loaded from there, as a trial on a mesh file would be."""
    from gpnav.simulation.loaders import load_terrain

    if kind == "mesh":
        return load_terrain(smooth_mesh(seed, Path(folder) / f"smooth-mesh-{seed}.ply"))
    if kind not in _MAKERS:
        raise ValueError(f"unknown held-out kind {kind!r} (known: {', '.join(KINDS)})")
    return _MAKERS[kind](seed)
