"""RRT* with footprint checks, edge and frontier nodes, goal and sub-goal (paper, III-C, III-D)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from planning_helpers import footprint_blocked, make_map, resample

from gpnav.config import PlannerConfig, RobotProfile
from gpnav.planning import STATUS_GOAL, STATUS_NONE, STATUS_SUBGOAL, plan_path


def wall_map() -> np.ndarray:
    """50 x 50 (10 m at 0.2 m): a 3-cell wall at x ~ 1.3 m with a 1.6 m gap at the top."""
    tau = np.zeros((50, 50))
    tau[:, 30:33] = 1.0
    tau[38:46, 30:33] = 0.0
    return tau


@pytest.mark.parametrize("shortcut", [True, False])
def test_path_around_a_wall_never_touches_a_blocked_cell(shortcut: bool, robot) -> None:
    planner = PlannerConfig(iterations=1500, shortcut=shortcut)
    m = make_map(wall_map())
    result = plan_path(m, (4.0, 0.0), planner, robot, seed=3)
    assert result.status == STATUS_GOAL and result.goal_reached
    res = m.geometry.resolution_m
    for points in (result.waypoints[:, :2], resample(result.waypoints, res / 4)):
        blocked = footprint_blocked(m, points, planner.tau_crit, robot.planner_footprint_cells)
        assert blocked.max() == 0
    assert result.max_traversability <= planner.tau_crit
    assert result.waypoints[:, 1].max() > 2.9  # it went through the gap


def test_goal_in_a_free_map_is_reached_exactly(planner, robot) -> None:
    m = make_map(np.zeros((50, 50)))
    result = plan_path(m, (3.3, -2.7), planner, robot, seed=0)
    assert result.status == STATUS_GOAL and result.goal_reached and result.subgoal is None
    np.testing.assert_allclose(result.waypoints[0], [0.0, 0.0, 0.0])
    np.testing.assert_allclose(result.waypoints[-1, :2], [3.3, -2.7])
    straight = math.hypot(3.3, -2.7)
    assert straight <= result.cost < 1.02 * straight


def tree_costs(nodes: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """Cost-to-come of every node by walking its parent chain (flat ground: 2D length)."""
    out = np.zeros(len(nodes))
    for i in range(len(nodes)):
        j, c = i, 0.0
        while parents[j] >= 0:
            c += float(np.hypot(*(nodes[j, :2] - nodes[parents[j], :2])))
            j = parents[j]
        out[i] = c
    return out


def test_goal_hangs_from_the_cheapest_node_within_tolerance(robot) -> None:
    planner = PlannerConfig(iterations=600, shortcut=False, goal_bias=0.0)
    m = make_map(np.zeros((50, 50)))
    goal = np.array([-3.1, 2.2])
    result = plan_path(m, tuple(goal), planner, robot, seed=5)
    assert result.goal_reached
    costs = tree_costs(result.nodes, result.parents)
    d = np.hypot(*(result.nodes[:, :2] - goal).T)
    interior = ~np.isin(np.arange(len(result.nodes)), [])
    frontier = (result.nodes[:, None, :] == result.frontier_nodes[None]).all(-1).any(-1)
    candidates = (d <= planner.goal_tolerance_m) & interior & ~frontier
    best = (costs + d)[candidates].min()
    assert result.cost == pytest.approx(best, rel=1e-9)


def test_goal_outside_the_map_gives_the_subgoal_of_least_cost_to_go(robot) -> None:
    tau = np.zeros((50, 50))
    tau[20:30, 35:40] = 1.0  # something to walk around
    goal = np.array([14.0, 6.0])
    planner = PlannerConfig(subgoal_rule="cost_to_go")
    result = plan_path(make_map(tau), tuple(goal), planner, robot, seed=1)
    assert result.status == STATUS_SUBGOAL
    nodes, parents = result.nodes[:, :2], result.parents
    cost = np.full(len(nodes), np.nan)
    cost[0] = 0.0
    while np.isnan(cost).any():  # rewiring may give a node a parent added after it
        ready = np.isnan(cost) & ~np.isnan(cost[parents])
        cost[ready] = cost[parents[ready]] + np.hypot(*(nodes[ready] - nodes[parents[ready]]).T)
    frontier = np.flatnonzero(
        np.isin(nodes.view([("", float)] * 2), result.frontier_nodes[:, :2].view([("", float)] * 2))
    )
    to_go = cost[frontier] + np.hypot(*(goal - nodes[frontier]).T)
    np.testing.assert_allclose(result.subgoal[:2], nodes[frontier[np.argmin(to_go)]])


@pytest.mark.parametrize("rule", ["circle", "square"])
def test_goal_outside_the_map_gives_the_papers_subgoal(rule: str, robot) -> None:
    planner = PlannerConfig(frontier_rule=rule, subgoal_rule="paper")
    tau = np.zeros((50, 50))
    tau[20:30, 35:40] = 1.0  # something to walk around
    m = make_map(tau)
    goal = np.array([14.0, 6.0])
    result = plan_path(m, tuple(goal), planner, robot, seed=1)
    assert result.status == STATUS_SUBGOAL and not result.goal_reached
    f = result.frontier_nodes[:, :2]
    assert len(f) > 5
    # paper's eq. (weighted_sum_optim), computed here independently
    d = np.sqrt(((goal - f) ** 2).sum(axis=1))
    r = 50 * 0.2 / 2
    e = np.abs(r - np.sqrt((f**2).sum(axis=1)))
    d_n = (d - d.min()) / (d.max() - d.min())
    e_n = (e - e.min()) / (e.max() - e.min())
    expected = f[np.argmin(0.8 * d_n + 0.2 * e_n)]
    np.testing.assert_allclose(result.subgoal[:2], expected)
    np.testing.assert_allclose(result.waypoints[-1, :2], expected)
    if rule == "circle":  # within the band of the circle, ahead of the robot; nothing beyond it
        assert np.all((np.hypot(*f.T) >= r - planner.frontier_band_m) & (np.hypot(*f.T) <= r))
        assert np.all(f[:, 0] > planner.frontier_min_x_m)
        assert np.hypot(*result.nodes[:, :2].T).max() <= r
        return
    # square: every frontier node's footprint crosses the map border; no other tree node's does
    rc = m.geometry.world_to_cell(f)
    assert ((rc.min(axis=1) < 1) | (rc.max(axis=1) > 48)).all()
    others = m.geometry.world_to_cell(result.nodes[:, :2])
    is_frontier = (result.nodes[:, None, :] == result.frontier_nodes[None]).all(-1).any(-1)
    inner = others[~is_frontier]
    assert ((inner.min(axis=1) >= 1) & (inner.max(axis=1) <= 48)).all()


def test_edge_nodes_lie_at_obstacle_boundaries(planner, robot) -> None:
    tau = np.zeros((50, 50))
    tau[10:40, 30:45] = 1.0  # a 3 m x 6 m block
    m = make_map(tau)
    result = plan_path(m, (4.0, 0.0), planner, robot, seed=2)
    edges = result.edge_nodes
    assert len(edges) > 10
    k = robot.planner_footprint_cells
    # the footprint at an edge node holds more than coll_max blocked cells ...
    assert (footprint_blocked(m, edges[:, :2], planner.tau_crit, k) > planner.coll_max).all()
    # ... yet a traversable cell lies within a cell and a footprint of it: the boundary
    xs, ys = m.geometry.cell_centres()
    free = np.stack([xs[tau <= planner.tau_crit], ys[tau <= planner.tau_crit]], axis=1)
    nearest_free = np.sqrt(((edges[:, None, :2] - free[None]) ** 2).sum(-1)).min(axis=1)
    res = m.geometry.resolution_m
    assert nearest_free.max() <= res + (k // 2) * res * math.sqrt(2) + 1e-9


def test_boxed_in_robot_has_no_traversable_path(planner, robot) -> None:
    tau = np.zeros((50, 50))
    tau[15:35, 15:35] = 1.0
    tau[18:32, 18:32] = 0.0  # a closed ring 0.6 m thick around the robot
    result = plan_path(make_map(tau), (4.0, 3.0), planner, robot, seed=0)
    assert result.status == STATUS_NONE and not result.goal_reached
    assert result.waypoints.shape == (0, 3) and len(result.frontier_nodes) == 0
    assert result.subgoal is None and math.isinf(result.cost)


@pytest.mark.parametrize(
    "case",
    ["all blocked", "robot in obstacle", "goal at robot", "goal in obstacle", "zero iterations"],
)
def test_degenerate_queries_do_not_crash(case: str, robot) -> None:
    tau = np.zeros((50, 50))
    planner = PlannerConfig(iterations=300)
    goal = (3.0, 1.0)
    if case == "all blocked":
        tau[:] = 1.0
    elif case == "robot in obstacle":
        tau[20:30, 20:30] = 1.0
        planner = dataclasses.replace(planner, clear_start_footprint=False)
    elif case == "goal at robot":
        goal = (0.0, 0.0)
    elif case == "goal in obstacle":
        tau[28:33, 38:43] = 1.0
    else:
        planner = dataclasses.replace(planner, iterations=0)
    result = plan_path(make_map(tau), goal, planner, robot, seed=0)
    if case in ("all blocked", "robot in obstacle", "zero iterations"):
        assert result.status == STATUS_NONE
    elif case == "goal at robot":
        assert result.status == STATUS_GOAL and result.cost == pytest.approx(0.0, abs=1e-9)
    else:
        assert result.status == STATUS_SUBGOAL  # the goal cannot be reached; a frontier can


def test_own_footprint_of_the_robot_counts_as_free(planner, robot) -> None:
    tau = np.zeros((50, 50))
    tau[24:27, 24:27] = 1.0  # noise right under the robot
    result = plan_path(make_map(tau), (3.0, 1.0), planner, robot, seed=0)
    assert result.status == STATUS_GOAL


def test_same_seed_same_plan(planner, robot) -> None:
    m = make_map(wall_map())
    a = plan_path(m, (4.0, 0.0), planner, robot, seed=11)
    b = plan_path(m, (4.0, 0.0), planner, robot, seed=11)
    c = plan_path(m, (4.0, 0.0), planner, robot, seed=12)
    for name in ("waypoints", "nodes", "parents", "edge_nodes", "frontier_nodes"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert a.cost == b.cost
    assert not np.array_equal(a.nodes, c.nodes)
    default = plan_path(m, (4.0, 0.0), planner, robot)
    assert default.seed == planner.seed


def test_lifted_to_3d_and_cost_is_terrain_length(robot) -> None:
    m = make_map(np.zeros((50, 50)))
    xs, _ = m.geometry.cell_centres()
    m.layers["elevation"] = (0.5 * xs).astype(np.float32)  # a 26.6 deg ramp along x
    result = plan_path(m, (4.0, 0.0), PlannerConfig(iterations=800), robot, seed=0)
    assert result.goal_reached
    rc = m.geometry.world_to_cell(result.nodes[:, :2])
    np.testing.assert_allclose(result.nodes[:, 2], m["elevation"][rc[:, 0], rc[:, 1]])
    assert result.cost == pytest.approx(4.0 * math.hypot(1.0, 0.5), rel=0.03)


def test_bad_goal_is_an_input_error(planner, robot) -> None:
    from gpnav.errors import InputError

    with pytest.raises(InputError):
        plan_path(make_map(np.zeros((10, 10))), (math.nan, 0.0), planner, robot)
    with pytest.raises(InputError):
        plan_path(make_map(np.zeros((10, 10))), (1.0, 2.0, 3.0), planner, RobotProfile())


@pytest.mark.parametrize("goal", [(-14.0, 0.0), (-9.0, 7.0), (-3.0, -12.0)])
def test_a_subgoal_never_lies_behind_the_robot(goal, planner, robot) -> None:
    """Default (circle) rule: with the goal behind, the sub-goal is still ahead of the robot (its
    x > -0.25 m), on the band of the circle, as near the goal as that allows."""
    m = make_map(np.zeros((50, 50)))
    result = plan_path(m, goal, planner, robot, seed=4)
    assert result.status == STATUS_SUBGOAL
    f = result.frontier_nodes[:, :2]
    assert len(f) > 5 and np.all(f[:, 0] > planner.frontier_min_x_m)
    assert result.subgoal[0] > planner.frontier_min_x_m
    d = np.hypot(*result.subgoal[:2])
    assert 5.0 - planner.frontier_band_m <= d <= 5.0
    # the square rule takes frontier nodes all round the map: there the sub-goal lies behind
    square = plan_path(m, goal, dataclasses.replace(planner, frontier_rule="square"), robot, seed=4)
    assert square.subgoal[0] < -1.0


def test_an_unknown_frontier_rule_is_a_config_error(robot) -> None:
    from gpnav.errors import ConfigError

    with pytest.raises(ConfigError, match="frontier_rule"):
        plan_path(make_map(np.zeros((10, 10))), (1.0, 0.0), PlannerConfig(frontier_rule="x"), robot)


def _rough_map():
    """50 x 50: tau from 0 to 0.5 in waves, two blocked patches, elevation with a ramp and bumps."""
    ys, xs = np.mgrid[0:50, 0:50] * 0.2 - 4.9
    tau = 0.25 + 0.25 * np.sin(1.3 * xs) * np.cos(0.9 * ys)
    tau[5:20, 30:36] = 1.0
    tau[32:40, 8:25] = 1.0
    m = make_map(tau)
    m.layers["elevation"] = (0.2 * xs + 0.1 * np.sin(2.0 * ys)).astype(np.float32)
    return m


def test_every_node_cost_is_its_path_cost_by_the_shared_routine(robot) -> None:
    """With a traversability cost the tree's stored costs equal the costs of the nodes' paths,
    edge by edge, recomputed by the one segment routine (choose-parent and rewire included)."""
    from gpnav.planning.segments import check_segments, planner_grid, tree_samples
    from gpnav.planning.tree import Tree, grow

    planner = PlannerConfig(iterations=1500, traversability_cost=2.0, shortcut=False)
    m = _rough_map()
    grid = planner_grid(m, planner, robot, free_xy=(0.0, 0.0))
    tree = Tree(planner.iterations + 1, np.zeros(2), 0.0, grid)
    grow(grid, tree, np.array([4.0, 3.0]), planner, np.random.default_rng(7))
    n = tree.n
    assert n > 300
    xy = np.stack([tree.x[:n], tree.y[:n]], axis=1)
    parent = tree.parent[:n]
    child = np.arange(1, n)
    t = tree_samples(planner, m.geometry.resolution_m)
    feasible, edge_cost, _ = check_segments(
        grid, xy[parent[child]], xy[child], planner.traversability_cost, t
    )
    assert feasible.all()
    recomputed = np.zeros(n)
    for i in range(1, n):  # walk each node's chain to the root
        j = i
        while j > 0:
            recomputed[i] += edge_cost[j - 1]
            j = int(parent[j])
    np.testing.assert_allclose(tree.cost[:n], recomputed, rtol=1e-9, atol=1e-9)
    # the tau term is in play: the costs exceed the 3D lengths
    _, length_3d, _ = check_segments(grid, xy[parent[child]], xy[child], 0.0, t)
    assert (edge_cost > 1.2 * length_3d).mean() > 0.5


def test_scalar_walk_of_extend_applies_the_rule_of_the_shared_routine(robot) -> None:
    """``_extend`` (a scalar walk, for speed) and ``segment_cells`` agree on random"""
    from gpnav.planning.segments import check_segments, planner_grid
    from gpnav.planning.tree import Growth, Tree

    planner = PlannerConfig(coll_max=100)  # no edge nodes: every segment is walked to its end
    m = _rough_map()
    grid = planner_grid(m, planner, robot)
    tree = Tree(2, np.zeros(2), 0.0, grid)
    growth = Growth.start(grid, tree, planner)
    rng = np.random.default_rng(3)
    t_step = np.asarray(growth.t_step)
    walked, routine = [], []
    for _ in range(400):
        a = rng.uniform(-4.6, 4.6, 2)
        b = a + rng.uniform(-0.35, 0.35, 2)
        tree.x[0], tree.y[0] = a
        tree.w[0] = tree.cell_units(*a)
        walked.append(growth._extend(0, a[0], a[1], b[0], b[1], tree.cell_units(*b)) >= 0)
        routine.append(bool(check_segments(grid, a[None], b[None], 0.0, t_step)[0][0]))
    assert walked == routine
    assert 50 < sum(walked) < 350  # both outcomes were exercised
