"""Score a map frame against the true surface (``gpnav map --terrain``).

Per posed frame, over the cells whose world position lies on the terrain
(``gpnav.evaluation.accuracy`` places the levelled sensor-frame map in the world):

- ``rmse_m``: elevation RMSE over the cells the map is confident about (sigma <= sigma_crit, the
  cells the uncertainty mask leaves to the planner);
- ``rmse_all_m``: the same over every cell;
- ``coverage_2sigma``: the share of every cell whose true height lies in mu +- 2 sigma (about
  0.95 for a calibrated GP);
- ``cells`` and ``confident_cells``.

A map run gathers these scores, frame by frame, into its summary under ``truth``.
"""

from __future__ import annotations

import math

import numpy as np

from gpnav.evaluation.accuracy import true_elevation
from gpnav.grid import map_to_world_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.simulation.terrain import Terrain


def score_frame(local_map: LocalMap, terrain: Terrain) -> dict[str, float | int]:
    """The scores of one posed frame (module docstring); NaN where no cell lies on the terrain."""
    xs, ys = local_map.geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], axis=-1), local_map.pose)
    on_terrain = terrain.inside(world[..., 0], world[..., 1])
    error = np.asarray(local_map["elevation"], float) - true_elevation(local_map, terrain)
    sigma = local_map.sigma
    confident = on_terrain & (sigma <= local_map.sigma_crit_m)

    def rmse(cells: np.ndarray) -> float:
        return float(np.sqrt(np.mean(error[cells] ** 2))) if cells.any() else math.nan

    coverage = np.abs(error[on_terrain]) <= 2.0 * sigma[on_terrain]
    return {
        "rmse_m": rmse(confident),
        "rmse_all_m": rmse(on_terrain),
        "coverage_2sigma": float(np.mean(coverage)) if coverage.size else math.nan,
        "cells": int(on_terrain.sum()),
        "confident_cells": int(confident.sum()),
    }
