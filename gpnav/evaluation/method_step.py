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
    """What a method produced for one scan; ``local_map`` is None when mapping failed.
    ``kept``: a ``look`` found the current path still clear, and made no plan."""

    local_map: LocalMap | None
    plan: PlanResult | None
    map_time_s: float
    plan_time_s: float
    error: str = ""
    kept: bool = False


class Method(Protocol):
    """A mapper + planner: one call per scan that needs a plan (docs/methods.md).

    A trial builds one method object per trial with ``factory(cfg, context)`` (the trial's full
    ``GpnavConfig`` and its ``MethodContext``), then calls ``step`` each time it needs a plan
    (at the start, near the end of the path, after a failed plan), with:

    - ``scan``: the LiDAR points (N, 3) in the sensor frame, with the localisation's estimate
      of the sensor's position and attitude (``scan.pose``: x, y, z, roll, pitch, yaw, fixed
      frame);
    - ``goal_xy_map``: the goal in the map frame of that pose (levelled, centred on the sensor,
      x along its heading);
    - ``seed``: the seed of this plan (every random choice should flow from it).

    It returns a ``MethodStep``: ``plan`` (a ``PlanResult``, waypoints (K, 3) in the same map
    frame from the robot to the goal or a sub-goal; ``baselines.path_plan`` makes one from a
    polyline; status "no traversable path" counts as a failed plan) and ``local_map`` (None is
    fine), with the seconds spent mapping and planning. A trial drives the waypoints with its
    controller and measures the rest.

    A method may also have ``look(scan, goal_xy_map, seed, path_xy_map) -> MethodStep``: map the
    scan, keep ``path_xy_map`` (the rest of the path it follows) when it stays clear on the new
    map, else plan as ``step`` does; a trial then looks again as the robot drives
    (``TrialConfig.rescan_distance_m``). With ``remember(scan) -> None`` it also gets scans
    that make no map, every ``TrialConfig.memory_scan_distance_m`` driven (off by default).
    """

    name: str

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep: ...
