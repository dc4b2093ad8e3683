"""The remaining distance from a sub-goal candidate to the goal, around what the robot has mapped.

Not in the paper. The paper scores frontier nodes by their straight distance to the goal and
to the map's circle (``gpnav.planning.frontier.select_subgoal``), so a robot facing a ridge
longer than its map picks a side by the angle of the nodes alone, and may turn back along the
ridge once the ridge leaves its map. With ``planner.subgoal_rule: cost_to_go`` the sub-goal is
the frontier node of least tree cost plus remaining distance (``gpnav.planning.rrt_star``); the
remaining distance comes from an ``ObstacleMemory`` when the method keeps one:

* the memory is a coarse grid in the fixed frame (the frame of the pose estimates, so drift
  moves it with the robot's own idea of where it is) of the cells the local maps saw blocked:
  tau > tau_crit where the map is sure of the height (sigma <= sigma_crit), or a drop, but not
  unseen ground (a blind spot is no obstacle to route round: it is gone once seen). A cell
  seen again takes the newer view, so ground blocked at a distance and clear from near is freed;
* a frontier node whose straight line to the goal crosses no remembered blocked cell keeps its
  straight distance; any other takes the shortest 8-connected path round the remembered blocked
  cells (unknown ground counts as free), one Dijkstra search from the goal per plan.

The memory only orders the sub-goal candidates: what the robot may drive over is still the
current local map's footprint check alone.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy import ndimage

from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.gridsearch import SearchTree


def _layer(local_map: LocalMap, name: str) -> np.ndarray:
    """A 0/1 layer of the map as bool; all False when the map has none."""
    if name not in local_map.layers:
        return np.zeros(local_map.geometry.shape, dtype=bool)
    return np.asarray(local_map[name]) > 0.5


class ObstacleMemory:
    """Blocked ground the local maps saw, on a coarse fixed-frame grid that grows as needed."""

    def __init__(
        self, resolution_m: float = 0.4, inflate_m: float = 0.4, margin_m: float = 10.0
    ) -> None:
        self.resolution_m = float(resolution_m)
        self.inflate_cells = int(math.ceil(inflate_m / resolution_m))
        self.margin_m = float(margin_m)
        self.blocked = np.zeros((0, 0), dtype=bool)
        self.origin_xy = np.zeros(2)

    @property
    def geometry(self) -> GridGeometry:
        return GridGeometry(self.blocked.shape, tuple(self.origin_xy), self.resolution_m)

    def _cover(self, xy: np.ndarray) -> None:
        """Grow the grid so it holds the points ``xy`` (K, 2) with the margin round them."""
        lo = np.floor((xy.min(axis=0) - self.margin_m) / self.resolution_m) * self.resolution_m
        hi = xy.max(axis=0) + self.margin_m
        if self.blocked.size:
            h, w = self.blocked.shape
            top = self.origin_xy + np.array([w, h]) * self.resolution_m
            if np.all(lo >= self.origin_xy) and np.all(hi <= top):
                return
            lo = np.minimum(lo, self.origin_xy)
            hi = np.maximum(hi, top)
        w, h = np.ceil((hi - lo) / self.resolution_m).astype(int) + 1
        grown = np.zeros((h, w), dtype=bool)
        if self.blocked.size:
            r0, c0 = np.round((self.origin_xy - lo)[::-1] / self.resolution_m).astype(int)
            grown[r0 : r0 + self.blocked.shape[0], c0 : c0 + self.blocked.shape[1]] = self.blocked
        self.blocked, self.origin_xy = grown, lo

    def add(self, local_map: LocalMap, tau_crit: float) -> None:
        """Take the view of ``local_map`` (with its fixed-frame pose) of the cells it is sure of."""
        if local_map.pose is None or not np.all(np.isfinite(local_map.pose[[0, 1, 5]])):
            return
        tau = local_map["traversability"]
        sure = local_map.sigma <= local_map.sigma_crit_m
        drop = _layer(local_map, "drop")
        unseen = ndimage.binary_dilation(_layer(local_map, "unseen"), np.ones((3, 3), bool))
        seen = (sure | drop) & ~unseen
        blocked = (sure & (tau > tau_crit)) | drop
        xs, ys = local_map.geometry.cell_centres()
        world = map_to_world_xy(np.stack([xs[seen], ys[seen]], axis=1), local_map.pose)
        if not len(world):
            return
        self._cover(world)
        flat = self._flat(world)
        n = self.blocked.size
        seen_cells = np.bincount(flat, minlength=n) > 0
        blocked_cells = np.bincount(flat, weights=blocked[seen], minlength=n) > 0
        view = self.blocked.ravel()
        view[seen_cells] = blocked_cells[seen_cells]
        self.blocked = view.reshape(self.blocked.shape)

    def _flat(self, world_xy: np.ndarray) -> np.ndarray:
        rc = self.geometry.world_to_cell(world_xy)
        h, w = self.blocked.shape
        return np.clip(rc[:, 0], 0, h - 1) * w + np.clip(rc[:, 1], 0, w - 1)

    def goal_cost(
        self, goal_world_xy: np.ndarray, pose: np.ndarray
    ) -> Callable[[np.ndarray], np.ndarray]:
        """The remaining distance (m) to ``goal_world_xy`` from map-frame points (K, 2) of a map
        at ``pose`` (module docstring); the straight distance where nothing blocks it."""
        goal = np.asarray(goal_world_xy, dtype=float)
        robot = np.asarray(pose[:2], dtype=float)
        if not self.blocked.any():
            return lambda xy: np.hypot(*(map_to_world_xy(xy, pose) - goal).T)
        self._cover(np.stack([goal, robot]))
        blocked = self.blocked
        if self.inflate_cells:
            k = 2 * self.inflate_cells + 1
            blocked = ndimage.binary_dilation(blocked, structure=np.ones((k, k), dtype=bool))
        free = ~blocked
        free.ravel()[self._flat(goal[None])[0]] = True
        around = SearchTree(free, self.geometry, tuple(goal)).dist
        step = self.resolution_m / 2

        def cost(xy_map: np.ndarray) -> np.ndarray:
            world = map_to_world_xy(xy_map, pose)
            straight = np.hypot(*(world - goal).T)
            samples = np.linspace(0.0, 1.0, int(np.ceil(straight.max() / step)) + 2)
            line = world[:, None] + (goal - world)[:, None] * samples[None, :, None]
            crossed = blocked.ravel()[self._flat(line.reshape(-1, 2))].reshape(line.shape[:2])
            detour = around[self._flat(world)]
            out = np.where(crossed[:, 1:-1].any(axis=1), detour, straight)
            return out if np.isfinite(out).any() else straight

        return cost
