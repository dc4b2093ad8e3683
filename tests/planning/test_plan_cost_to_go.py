"""Sub-goals by cost to go: the heading they give on open ground, and the remembered obstacles
the remaining distance goes round."""

from __future__ import annotations

import math

import numpy as np
import pytest
from planning_helpers import make_map

from gpnav.config import PlannerConfig, RobotProfile
from gpnav.planning.cost_to_go import ObstacleMemory
from gpnav.planning.rrt_star import plan_path

GOAL = (30.0, 0.0)
COST_TO_GO = PlannerConfig(subgoal_rule="cost_to_go")


def _bearing_deg(plan) -> float:
    x, y = plan.subgoal[:2]
    return math.degrees(math.atan2(y, x))


@pytest.mark.parametrize("seed", range(8))
def test_on_open_ground_the_subgoal_lies_on_the_way_to_the_goal(seed: int) -> None:
    # The paper's distance-to-circle term prefers a node on the circle's edge 25 deg off the goal
    # to one 0.2 m inside it on the goal's ray: a robot zigzags from sub-goal to sub-goal.
    plan = plan_path(make_map(np.zeros((50, 50))), GOAL, COST_TO_GO, RobotProfile(), seed=seed)
    assert plan.status == "subgoal"
    assert abs(_bearing_deg(plan)) < 8.0


def test_the_paper_rule_is_kept_as_a_choice() -> None:
    planner = PlannerConfig(subgoal_rule="paper")
    bearings = [
        abs(
            _bearing_deg(
                plan_path(make_map(np.zeros((50, 50))), GOAL, planner, RobotProfile(), seed=s)
            )
        )
        for s in range(8)
    ]
    assert max(bearings) > 8.0  # what the cost-to-go rule mends


def _wall_map(pose) -> object:
    """Flat ground with a sure wall 3 m ahead across y in [-4, 2] (map frame)."""
    tau = np.zeros((50, 50))
    tau[5:35, 40:42] = 1.0
    local_map = make_map(tau, pose=pose)
    local_map.layers["variance"][:] = 0.01**2
    return local_map


def test_the_remaining_distance_goes_round_a_remembered_wall() -> None:
    memory = ObstacleMemory()
    pose = np.array([10.0, 5.0, 0.0, 0.0, 0.0, math.pi / 2])  # heading +y in the fixed frame
    memory.add(_wall_map(pose), tau_crit=0.6)
    goal_world = np.array([10.0, 25.0])
    cost = memory.goal_cost(goal_world, pose)
    behind, beside = np.array([[2.0, 0.0]]), np.array([[2.0, 4.8]])  # map frame
    straight_behind = 25.0 - 5.0 - 2.0
    assert cost(behind)[0] > straight_behind + 2.0  # round the wall's end, 2 m to the side
    beside_world = np.array([10.0 - 4.8, 7.0])
    assert cost(beside)[0] == pytest.approx(np.hypot(*(goal_world - beside_world)))


def test_ground_seen_clear_from_near_frees_what_was_blocked_from_far() -> None:
    memory = ObstacleMemory()
    pose = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    memory.add(_wall_map(pose), tau_crit=0.6)
    assert memory.blocked.any()
    clear = make_map(np.zeros((50, 50)), pose=pose)
    clear.layers["variance"][:] = 0.01**2
    memory.add(clear, tau_crit=0.6)
    assert not memory.blocked.any()


def test_unsure_and_unseen_ground_is_no_remembered_obstacle() -> None:
    memory = ObstacleMemory()
    pose = np.zeros(6)
    unsure = _wall_map(pose)
    unsure.layers["variance"][:] = 1.0  # sigma 1 m: the uncertainty mask, not an obstacle
    memory.add(unsure, tau_crit=0.6)
    assert not memory.blocked.any()
    unseen = _wall_map(pose)
    unseen.layers["unseen"] = np.ones((50, 50), np.float32)
    memory.add(unseen, tau_crit=0.6)
    assert not memory.blocked.any()


def test_a_plan_with_the_memory_turns_to_the_open_end_of_a_remembered_wall() -> None:
    # A wall seen earlier 7 m ahead, beyond the map, from y = -3 m to y = 14 m: open to the right.
    tau = np.zeros((90, 10))
    tau[5:, 4:6] = 1.0
    seen = make_map(tau, pose=np.array([7.0, 5.0, 0.0, 0.0, 0.0, 0.0]))
    seen.layers["variance"][:] = 0.01**2
    memory = ObstacleMemory()
    memory.add(seen, tau_crit=0.6)
    robot = make_map(np.zeros((50, 50)), pose=np.zeros(6))
    goal = (20.0, 4.0)
    cost = memory.goal_cost(np.array(goal), robot.pose)
    plans = [
        plan_path(robot, goal, COST_TO_GO, RobotProfile(), seed=s, goal_cost=cost) for s in range(4)
    ]
    assert all(p.status == "subgoal" and p.subgoal[1] < -2.0 for p in plans)
    straight = [plan_path(robot, goal, COST_TO_GO, RobotProfile(), seed=s) for s in range(4)]
    assert all(p.subgoal[1] > 0.0 for p in straight)  # without the memory: towards the wall
