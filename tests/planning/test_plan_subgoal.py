"""Sub-goal choice: the paper's weighted sum, and the optional visited term."""

from __future__ import annotations

import numpy as np

from gpnav.planning.frontier import select_subgoal

FRONTIER = np.array([[5.0, 1.0], [5.0, -1.0], [-5.0, 0.0], [0.0, 5.0]])
GOAL = np.array([20.0, 0.0])
CENTRE = np.zeros(2)


def _paper_choice(alpha1: float, alpha2: float) -> int:
    d = np.hypot(*(GOAL - FRONTIER).T)
    e = np.abs(5.0 - np.hypot(*FRONTIER.T))
    norm = lambda v: (v - v.min()) / (v.max() - v.min())  # noqa: E731
    return int(np.argmin(alpha1 * norm(d) + alpha2 * norm(e)))


def test_the_paper_weights_pick_the_frontier_node_nearest_the_goal() -> None:
    chosen = select_subgoal(FRONTIER, GOAL, CENTRE, 5.0, 0.8, 0.2)
    assert chosen == _paper_choice(0.8, 0.2)
    assert chosen in (0, 1)


def test_the_visited_term_steers_away_from_where_the_robot_came_from() -> None:
    visited = np.array([[5.0, 3.0]])  # the robot came from beyond node 0
    assert select_subgoal(FRONTIER, GOAL, CENTRE, 5.0, 0.8, 0.2, visited, 0.0) in (0, 1)
    assert select_subgoal(FRONTIER, GOAL, CENTRE, 5.0, 0.8, 0.2, visited, 0.6) == 1
