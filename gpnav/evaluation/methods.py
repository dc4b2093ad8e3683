"""Navigation methods a trial can run: the table ``METHODS`` from a name to a mapper + planner.

A method turns one scan and the goal (map frame) into a ``MethodStep``: the local map it built
and the plan on it. A trial makes one method object per trial (``make_method``), so state such as
the warm-started elevation model lives in that object. The table lists the paper's method
(``gp-rrt``, here) and the baselines (gpnav/evaluation/baselines.py); each entry is called as
``factory(cfg, context)`` with the ``MethodContext`` of the trial. ``check_method`` is the one
check of a method name.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.errors import ConfigError
from gpnav.evaluation.baselines import GridRrtMethod, OracleMethod, PutnLikeMethod
from gpnav.evaluation.method_step import Method, MethodContext, MethodStep
from gpnav.grid import world_to_map_xy
from gpnav.ingest.scan import Scan

__all__ = ["METHODS", "Method", "MethodContext", "MethodStep", "check_method", "make_method"]


class GpRrtMethod:
    """The paper's method: the SGP map of ``gpnav map`` and the RRT* of ``gpnav plan``."""

    name = "gp-rrt"

    def __init__(self, cfg: GpnavConfig, context: MethodContext | None = None) -> None:
        from gpnav.mapping.memory import PointMemory
        from gpnav.mapping.sgp import SGPElevationMap

        self.cfg = cfg
        self.model = SGPElevationMap(cfg.sgp)  # warm-starts from frame to frame
        self.memory = PointMemory(cfg.preprocess.memory_scans)
        self.visited: list[np.ndarray] = []  # sensor positions of past scans, fixed frame

    def step(self, scan: Scan, goal_xy_map: tuple[float, float], seed: int) -> MethodStep:
        return self.look(scan, goal_xy_map, seed, None)

    def look(
        self,
        scan: Scan,
        goal_xy_map: tuple[float, float],
        seed: int,
        path_xy_map: np.ndarray | None,
    ) -> MethodStep:
        """Map the scan; keep ``path_xy_map`` when it is still clear on the new map (no plan),
        else plan (``step`` is a look without a path)."""
        from gpnav.errors import FitError, InputError
        from gpnav.mapping.pipeline import map_scan
        from gpnav.planning.rrt_star import plan_path
        from gpnav.planning.segments import path_clear

        t0 = time.perf_counter()
        try:
            local_map = map_scan(scan, self.cfg, self.model, self.memory)
        except (FitError, InputError) as exc:  # too few points, or none left after cropping
            self.model.reset()
            return MethodStep(None, None, time.perf_counter() - t0, 0.0, str(exc))
        t1 = time.perf_counter()
        visited = None
        if scan.pose is not None:
            if self.visited:
                visited = world_to_map_xy(np.asarray(self.visited), scan.pose)
            self.visited.append(np.asarray(scan.pose[:2], dtype=float))
        planner, robot = self.cfg.planner, self.cfg.robot
        if path_xy_map is not None and path_clear(local_map, path_xy_map, planner, robot):
            return MethodStep(local_map, None, t1 - t0, time.perf_counter() - t1, kept=True)
        plan = plan_path(
            local_map,
            goal_xy_map,
            planner,
            robot,
            start_xy=(0.0, 0.0),
            seed=seed,
            visited_xy=visited,
        )
        return MethodStep(local_map, plan, t1 - t0, time.perf_counter() - t1)


MethodFactory = Callable[[GpnavConfig, MethodContext], Method]
METHODS: dict[str, MethodFactory] = {
    "gp-rrt": GpRrtMethod,
    "grid-rrt": GridRrtMethod,
    "putn-like": PutnLikeMethod,
    "oracle": OracleMethod,
}


def check_method(name: str, where: str = "") -> None:
    """ConfigError unless ``name`` is in ``METHODS``; ``where`` prefixes the message."""
    if name not in METHODS:
        prefix = f"{where}: " if where else ""
        raise ConfigError(f"{prefix}unknown method {name!r} (known: {', '.join(METHODS)})")


def make_method(name: str, cfg: GpnavConfig, context: MethodContext | None = None) -> Method:
    """A fresh method object called ``name`` for one trial."""
    check_method(name)
    return METHODS[name](cfg, context if context is not None else MethodContext())
