"""RRT* with footprint checks, edge and frontier nodes, and sub-goal selection."""

from gpnav.planning.frontier import select_subgoal
from gpnav.planning.rrt_star import STATUS_GOAL, STATUS_NONE, STATUS_SUBGOAL, PlanResult, plan_path

__all__ = [
    "STATUS_GOAL",
    "STATUS_NONE",
    "STATUS_SUBGOAL",
    "PlanResult",
    "plan_path",
    "select_subgoal",
]
