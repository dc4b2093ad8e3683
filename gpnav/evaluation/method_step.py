"""What a navigation method is to a trial: the ``Method`` protocol, its context and its step.

Kept apart from the table of methods (gpnav.evaluation.methods) so that every method module,
the paper's and the baselines, depends on these types and the table depends on the methods,
never the other way round.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from gpnav.ingest.scan import Scan
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.rrt_star import PlanResult
from gpnav.simulation.terrain import Terrain


@dataclass
class MethodContext:
    """What a trial tells a method beyond each scan: the ground-truth terrain (fixed frame), for
    the oracle and for the extent of a global map."""

    terrain: Terrain | None = None


@dataclass
class MethodStep:
    """What a method produced for one scan; ``local_map`` is None when mapping failed."""

    local_map: LocalMap | None
    plan: PlanResult | None
    map_time_s: float
    plan_time_s: float
    error: str = ""


class Method(Protocol):
    """A mapper + planner: one call per scan that needs a plan."""

    name: str

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep: ...
