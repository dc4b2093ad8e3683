"""A path is kept while ``path_clear`` says the planner could still take it."""

from __future__ import annotations

import numpy as np

from gpnav.planning.rrt_star import plan_path
from gpnav.planning.segments import path_clear
from tests.planning.planning_helpers import footprint_blocked, make_map, resample


def test_a_planned_path_is_clear_on_its_own_map(planner, robot) -> None:
    tau = np.zeros((50, 50))
    tau[20:30, 30:34] = 1.0  # a wall ahead of the robot
    local_map = make_map(tau)
    plan = plan_path(local_map, (4.0, 0.0), planner, robot, seed=3)
    assert plan.ok
    assert path_clear(local_map, plan.waypoints[:, :2], planner, robot)


def test_a_path_across_a_new_obstacle_is_not_clear(planner, robot) -> None:
    path = np.array([[0.0, 0.0], [2.0, 0.0], [4.0, 0.5]])
    tau = np.zeros((50, 50))
    assert path_clear(make_map(tau), path, planner, robot)
    tau[22:28, 34:36] = 1.0  # x 1.8 .. 2.2 m, across the path
    blocked_map = make_map(tau)
    points = resample(path, 0.05)
    k = robot.planner_footprint_cells
    assert footprint_blocked(blocked_map, points, planner.tau_crit, k).max() > 0
    assert not path_clear(blocked_map, path, planner, robot)


def test_only_the_part_of_a_path_inside_the_map_is_judged(planner, robot) -> None:
    tau = np.zeros((50, 50))
    path = np.array([[0.0, 0.0], [4.0, 0.0], [9.0, 0.0]])  # leaves the 10 m map at x = 5 m
    assert path_clear(make_map(tau), path, planner, robot)
