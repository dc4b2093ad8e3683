"""The grid-search reference path."""

from __future__ import annotations

import math

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.planning.gridsearch import shortest_grid_path


def test_free_grid_gives_the_straight_and_diagonal_lengths() -> None:
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    free = np.ones(g.shape, bool)
    path, length = shortest_grid_path(free, g, (0.0, 0.0), (4.0, 0.0))
    assert math.isclose(length, 4.0, rel_tol=1e-9)
    ends = g.cell_to_world(g.world_to_cell(np.array([[0.0, 0.0], [4.0, 0.0]])))
    np.testing.assert_allclose(path[[0, -1]], ends, atol=1e-9)
    _, diag = shortest_grid_path(free, g, (0.0, 0.0), (4.0, 4.0))
    assert math.isclose(diag, 4.0 * math.sqrt(2.0), rel_tol=1e-9)


def test_path_detours_through_the_gap_and_never_cuts_corners() -> None:
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    free = np.ones(g.shape, bool)
    free[:, 30] = False
    free[45, 30] = True  # one gap near the top
    path, length = shortest_grid_path(free, g, (0.0, 0.0), (4.0, 0.0))
    rc = g.world_to_cell(path)
    assert free[rc[:, 0], rc[:, 1]].all()
    steps = np.diff(rc, axis=0)
    assert np.abs(steps).max() == 1
    diagonal = (steps != 0).all(axis=1)
    # both cells a diagonal move cuts past are free
    a = rc[:-1][diagonal]
    d = steps[diagonal]
    assert free[a[:, 0] + d[:, 0], a[:, 1]].all() and free[a[:, 0], a[:, 1] + d[:, 1]].all()
    assert length > 2 * 4.0  # it must climb to the gap at y = 4 and back


def test_unreachable_goal_and_blocked_start_give_inf() -> None:
    g = GridGeometry.centred(4.0, 4.0, 0.2)
    free = np.ones(g.shape, bool)
    free[:, 14] = False
    assert shortest_grid_path(free, g, (0.0, 0.0), (1.8, 0.0))[1] == math.inf
    free[10, 10] = False
    path, length = shortest_grid_path(free, g, (0.0, 0.0), (-1.0, 0.0))
    assert length == math.inf and path.shape == (0, 2)
    assert shortest_grid_path(free, g, (0.0, 0.0), (9.0, 0.0))[1] == math.inf
