"""Where the local map ends for the planner: frontier nodes and the sub-goal (paper, III-C, III-D).

Frontier nodes (``planner.frontier_rule``). The paper adds n_new to V_F when "m_delta centred on
n_new lies outside the local map" and, for sub-goal selection, "considers the local map as a circle
around the robot with a radius r equal to half the map width" (Sec. III-C, III-D). The authors'
planner works on that circle: a new node beyond it is dropped before any check, and a frontier node
is one near the circle and ahead of the robot. gpnav's default ``circle`` rule follows it: with d
the node's distance from the robot (``start_xy``) and x its coordinate along the map's x axis (the
robot's heading in a gpnav map, whose yaw stays in the sensor frame) relative to the robot,

* d > r: rejected (never sampled into the tree, not an edge node);
* r - ``frontier_band_m`` <= d <= r and x > ``frontier_min_x_m`` (-0.25 m): a frontier node;
* otherwise an ordinary node.

So a sub-goal never lies behind the robot, where at a ridge the distance-to-goal term would be
nearly as good as ahead and the robot would shuttle between the two. The goal counts as inside the
map when d <= r; a goal outside is sampled (``goal_bias``, 5 % of the samples, after the authors'
code) on the ray from the robot to it, in the middle of the band. ``square`` is the paper's literal
rule: n_new is a frontier node when its footprint window leaves the square map, in any direction,
and the goal is sampled where the ray from the map centre leaves the map.

Without a path to the goal, the sub-goal is

    g* = argmin_{n_i in V_F} alpha1 D(n_i) + alpha2 E(n_i),
    D = norm(||G - n_i||),  E = norm(|r - ||n_i - c|||),

with r half the map width, c the robot (``circle``) or the map centre (``square``; the robot in a
gpnav map) and norm the min-max normalisation over V_F (v - min) / (max - min), 0 when all values
are equal.
"""

from __future__ import annotations

import math
import typing

import numpy as np

from gpnav.config import FrontierRule, PlannerConfig
from gpnav.errors import ConfigError
from gpnav.planning.footprint import FootprintGrid

FRONTIER_RULES = typing.get_args(FrontierRule)


class Frontier:
    """Where the local map ends for the planner: frontier nodes, rejected nodes, the goal's sample.

    See the module docstring; ``circle`` after the paper's circle and the authors' planner,
    ``square`` the paper's literal footprint-leaves-the-map rule.
    """

    def __init__(self, planner: PlannerConfig, grid: FootprintGrid, robot_xy: np.ndarray) -> None:
        if planner.frontier_rule not in FRONTIER_RULES:
            raise ConfigError(
                f"planner.frontier_rule: unknown {planner.frontier_rule!r} "
                f"(known: {', '.join(FRONTIER_RULES)})"
            )
        g = grid.geometry
        self.circle = planner.frontier_rule == "circle"
        self.robot_x, self.robot_y = float(robot_xy[0]), float(robot_xy[1])
        self.radius_m = g.width * g.resolution_m / 2
        self.band_m = float(planner.frontier_band_m)
        inner = max(self.radius_m - self.band_m, 0.0)
        self.outer2, self.inner2 = self.radius_m**2, inner**2
        self.min_x_m = float(planner.frontier_min_x_m)
        self.border = grid.border.tolist()
        xmin, xmax, ymin, ymax = g.extent_m
        self.map_centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])

    @property
    def centre(self) -> np.ndarray:
        """The centre c of the sub-goal term E."""
        return np.array([self.robot_x, self.robot_y]) if self.circle else self.map_centre

    def beyond(self, x: float, y: float) -> bool:
        """A new node the planner drops: outside the circle (never, under the square rule)."""
        if not self.circle:
            return False
        dx, dy = x - self.robot_x, y - self.robot_y
        return dx * dx + dy * dy > self.outer2

    def is_frontier(self, x: float, y: float, cell: int) -> bool:
        """Whether a traversable new node at (x, y), in flat cell ``cell``, is a frontier node."""
        if not self.circle:
            return self.border[cell]
        dx, dy = x - self.robot_x, y - self.robot_y
        return dx * dx + dy * dy >= self.inner2 and dx > self.min_x_m

    def goal_inside(self, geometry, goal: np.ndarray) -> bool:
        """Whether the goal lies in the local map (the circle, or the square)."""
        if not self.circle:
            return bool(geometry.contains(goal))
        return math.hypot(goal[0] - self.robot_x, goal[1] - self.robot_y) <= self.radius_m

    def goal_sample(self, geometry, goal: np.ndarray, goal_in_map: bool) -> np.ndarray:
        """The goal, or a point towards it on the map's frontier."""
        if goal_in_map or not self.circle:
            return _goal_sample(geometry, goal, goal_in_map)
        robot = np.array([self.robot_x, self.robot_y])
        d = goal - robot
        return robot + d * (self.radius_m - self.band_m / 2) / max(float(np.hypot(*d)), 1e-12)


def _goal_sample(geometry, goal: np.ndarray, goal_in_map: bool) -> np.ndarray:
    """The goal, or where the ray from the map centre to the goal leaves the map."""
    if goal_in_map:
        return goal
    xmin, xmax, ymin, ymax = geometry.extent_m
    centre = np.array([(xmin + xmax) / 2, (ymin + ymax) / 2])
    d = goal - centre
    half = np.array([(xmax - xmin) / 2, (ymax - ymin) / 2]) * (1.0 - 1e-6)
    scale = np.min(half / np.maximum(np.abs(d), 1e-12))
    return centre + d * min(scale, 1.0)


def select_subgoal(
    frontier_xy: np.ndarray,
    goal_xy: np.ndarray,
    centre_xy: np.ndarray,
    radius_m: float,
    alpha_distance: float,
    alpha_edge: float,
    visited_xy: np.ndarray | None = None,
    alpha_visited: float = 0.0,
    visited_radius_m: float = 2.0,
) -> int:
    """Index of g* = argmin alpha1 D + alpha2 E (+ alpha3 V) over the frontier nodes (F, 2), D and
    E min-max normalised over them (see the module docstring).

    V, off unless ``alpha_visited`` > 0 (an extension, not in the paper), is how close a node lies
    to where the robot has already been (``visited_xy`` (K, 2), same frame):
    exp(-d^2 / (2 visited_radius_m^2)) of the distance d to the nearest visited point. It keeps a
    robot from shuttling between two sub-goals in front of an obstacle.
    """

    def norm(v: np.ndarray) -> np.ndarray:
        span = v.max() - v.min()
        return (v - v.min()) / span if span > 0 else np.zeros_like(v)

    dist_goal = np.hypot(*(goal_xy - frontier_xy).T)
    dist_circle = np.abs(radius_m - np.hypot(*(frontier_xy - centre_xy).T))
    score = alpha_distance * norm(dist_goal) + alpha_edge * norm(dist_circle)
    if alpha_visited > 0 and visited_xy is not None and len(visited_xy):
        d = np.min(np.linalg.norm(frontier_xy[:, None] - visited_xy[None], axis=-1), axis=1)
        score = score + alpha_visited * np.exp(-(d**2) / (2 * visited_radius_m**2))
    return int(np.argmin(score))
