"""The paper's test environments A and B, its tasks T1-T4 and per-environment configuration.

Both terrains are gpnav's own, generated from closed-form functions (no randomness), so the same
call gives the same arrays and the metrics can ask the analytic ground truth at any point:

- **A**: a reconstruction of the PUTN "mountain" scene (20 m x 20 m around the origin): a massif
  up to about 2.1 m high around y in [3, 10], arms reaching east to (6, 3) and south-west to
  (-6.5, 2.5), two small mounds near y = -7, flat ground (z = 0) elsewhere. The south-west arm
  stands between T1's start (-8, 8) and goal (0, -4) with flanks steeper than the Husky's 30 deg;
  the way round leads west of it. The raster extends 6 m beyond the 20 m scene on flat ground (the
  scene's ground plane) so a 10 m local map never looks past its edge.
- **B**: rugged, steep and slightly undulating ground over x in [-21, 29] m, y in [-15, 26] m
  (T2-T4's area plus a 6 m margin): gentle undulations and small bumps (slopes below about
  0.3 rad, drivable) with steep ridges and hills (flanks above 1 rad) placed so every task's
  straight line is unsafe: a horseshoe ridge open to the north holds T2's goal, so T2 must go
  round it (as the paper's 38 m T2 path against 20.6 m straight suggests), T3 skirts its corner,
  and a ridge across T4's line forces a short detour.

Obstacles are "mesas" along polylines: ``height * (1 - tanh((d - r) / w)) / 2`` of the distance
``d`` to the polyline, i.e. a flat top of half-width ``r`` whose flanks peak at a slope of
``atan(height / (2 w))``. Summed with smooth undulations they give a smooth height function.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from gpnav.errors import InputError
from gpnav.grid import GridGeometry
from gpnav.simulation.terrain import Terrain

RESOLUTION_M = 0.1  # raster cell size of both environments (the physics heightfield)


@dataclass(frozen=True)
class Task:
    """A navigation task of the paper: drive in ``env`` from ``start_xy`` to ``goal_xy`` (m)."""

    name: str
    env: str
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]

    @property
    def straight_length_m(self) -> float:
        """Planar length of the straight start-goal line, m."""
        return float(
            np.hypot(self.goal_xy[0] - self.start_xy[0], self.goal_xy[1] - self.start_xy[1])
        )


TASKS: dict[str, Task] = {
    "T1": Task("T1", "A", (-8.0, 8.0), (0.0, -4.0)),
    "T2": Task("T2", "B", (-7.0, -7.0), (3.0, 11.0)),
    "T3": Task("T3", "B", (-7.0, -7.0), (10.0, 18.0)),
    "T4": Task("T4", "B", (-13.0, 13.0), (21.0, -7.0)),
}

# Configuration overrides per environment (nested, for gpnav.config.merge), after the authors'
# launch files: the Husky's critical slope and flatness, the planner's iterations and the
# replanning distance to the end of the path (the trial config's), the controller's speed limit
# (B: 0.6 m/s, the authors' diff_drive.yaml; A keeps 0.7 m/s: the paper's T1 v_avg of 0.71 m/s is
# above 0.6). tau_crit is 0.6 in both, on gpnav's absolute traversability scale (see
# PlannerConfig.tau_crit): a plane at the robot's critical slope scores w_slope + w_flatness = 0.6.
# ``gpnav trial --preset A|B`` applies one to any terrain.
ENV_PRESETS: dict[str, dict] = {
    "A": {
        "robot": {"slope_crit_rad": 0.5236, "flatness_crit_rad": 0.5236},
        "planner": {"tau_crit": 0.6, "iterations": 1200},
        "trial": {"replan_distance_m": 1.8},
        "controller": {"max_speed_mps": 0.7},
    },
    "B": {
        "robot": {"slope_crit_rad": 0.436, "flatness_crit_rad": 0.436},
        "planner": {"tau_crit": 0.6, "iterations": 1000},
        "trial": {"replan_distance_m": 1.4},
        "controller": {"max_speed_mps": 0.6},
        # measured: T2 with ground truth, seeds 0-9, 7/10 at the default 80 inducing points and
        # 10/10 (38.0 +- 2.7 m) at 300 (the authors used 500); about 5x the map time per frame
        "sgp": {"inducing_points": 300},
    },
}


def task(name: str) -> Task:
    """The task called ``name`` (T1..T4, case-insensitive)."""
    key = name.strip().upper()
    if key not in TASKS:
        raise InputError(f"unknown task {name!r} (known: {', '.join(TASKS)})")
    return TASKS[key]


def polyline_distance_m(x: np.ndarray, y: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Distance (m) from points (x, y) to the polyline through ``vertices`` (K x 2)."""
    p = np.stack([np.asarray(x, float), np.asarray(y, float)], axis=-1)[..., None, :]
    a = vertices[:-1]
    ab = vertices[1:] - a
    t = np.clip(((p - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1).min(axis=-1)


def mesa(
    x: np.ndarray,
    y: np.ndarray,
    vertices: list[tuple[float, float]],
    height_m: float,
    half_width_m: float,
    flank_m: float,
) -> np.ndarray:
    """A ridge along ``vertices`` (a single vertex: a round hill), flat on top, smooth flanks.

    Peak flank slope is ``atan(height_m / (2 flank_m))``.
    """
    v = np.asarray(vertices, float)
    if len(v) == 1:
        v = np.vstack([v, v + 1e-9])
    d = polyline_distance_m(x, y, v)
    return 0.5 * height_m * (1.0 - np.tanh((d - half_width_m) / flank_m))


def bump(x: np.ndarray, y: np.ndarray, cx: float, cy: float, height_m: float, sigma_m: float):
    """A Gaussian mound; its peak slope is ``atan(0.607 height_m / sigma_m)``."""
    return height_m * np.exp(
        -((np.asarray(x) - cx) ** 2 + (np.asarray(y) - cy) ** 2) / (2 * sigma_m**2)
    )


def env_a_height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Environment A's height (m) at (x, y): the mountain scene on flat ground."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    z = (
        mesa(x, y, [(-1.2, 7.9), (3.0, 7.9)], 1.25, 2.3, 0.45)  # the massif
        + bump(x, y, -0.2, 6.3, 0.9, 1.1)  # its summit
        + mesa(x, y, [(1.5, 4.4), (4.5, 3.6), (6.3, 2.5)], 0.8, 1.4, 0.35)  # east arm
        + bump(x, y, 3.4, 1.8, 0.45, 0.5)  # knoll on the east arm
        + mesa(x, y, [(6.3, 2.5), (6.8, 0.2)], 0.35, 0.8, 0.6)  # its gentle tail
        + mesa(x, y, [(-6.4, 2.4), (-4.5, 3.3), (-2.6, 5.2)], 0.85, 0.9, 0.3)  # south-west arm
        + bump(x, y, -6.3, 2.4, 0.25, 0.5)
        + bump(x, y, -5.0, -7.1, 0.7, 0.75)  # the two mounds
        + bump(x, y, 5.7, -7.1, 0.7, 0.75)
    )
    # Cut the scene off at its 20 m square, like the mesh's edge, so the apron is flat.
    fade = 0.25 * (1 - np.tanh((np.abs(x) - 10.3) / 0.3)) * (1 - np.tanh((np.abs(y) - 10.3) / 0.3))
    return z * fade


def env_b_height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Environment B's height (m) at (x, y): undulating, rugged ground with steep ridges."""
    x = np.asarray(x, float)
    y = np.asarray(y, float)
    undulation = (
        0.018 * x
        + 0.012 * y
        + 0.45 * np.sin(0.21 * x + 0.4) * np.cos(0.17 * y - 0.3)
        + 0.25 * np.sin(0.13 * x - 0.19 * y + 1.1)
        + 0.18 * np.cos(0.33 * x + 0.26 * y + 0.7)
    )
    rugged = 0.035 * np.sin(1.9 * x + 0.6 * y) * np.cos(1.4 * y - 0.5 * x + 0.9) + 0.025 * np.sin(
        2.6 * y + 1.3
    ) * np.sin(2.2 * x - 0.4)
    obstacles = (
        # Horseshoe ridge round T2's goal (3, 11), open to the north.
        mesa(x, y, [(0.0, 15.5), (0.0, 8.0), (6.0, 8.0), (6.0, 15.5)], 2.4, 0.6, 0.5)
        # Ridge across T4's line near (11, -1.1).
        + mesa(x, y, [(8.6, -5.2), (13.4, 3.0)], 2.0, 0.5, 0.45)
        # Steep hills elsewhere that the robot has to respect.
        + mesa(x, y, [(-12.0, -2.0)], 1.8, 1.2, 0.4)
        + mesa(x, y, [(16.0, 13.0), (19.0, 10.0)], 2.2, 0.8, 0.5)
        + mesa(x, y, [(-6.0, 17.0)], 1.5, 1.0, 0.4)
        + mesa(x, y, [(20.0, -12.0)], 1.6, 1.5, 0.45)
    )
    return undulation + rugged + obstacles


_BUILDERS = {
    "A": (env_a_height, GridGeometry((321, 321), (-16.0, -16.0), RESOLUTION_M)),
    "B": (env_b_height, GridGeometry((411, 501), (-21.0, -15.0), RESOLUTION_M)),
}


@cache
def _environment(key: str) -> Terrain:
    fn, geometry = _BUILDERS[key]
    terrain = Terrain.from_function(fn, geometry, f"env_{key}")
    terrain.heights.flags.writeable = False  # shared by every caller through the cache
    return terrain


def environment(name: str) -> Terrain:
    """Environment ``name`` ("A" or "B", case-insensitive) as a terrain with its height function.

    Deterministic and cached: every call returns the same (read-only) terrain.
    """
    key = name.strip().upper()
    if key not in _BUILDERS:
        raise InputError(f"unknown environment {name!r} (known: {', '.join(_BUILDERS)})")
    return _environment(key)
