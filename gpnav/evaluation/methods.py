"""Navigation methods a trial can run: a registry from a name to a mapper + planner strategy.

A method turns one scan and the goal (map frame) into a ``MethodStep``: the local map it built
and the plan on it. A trial makes one method object per trial (``make_method``), so state such as
the warm-started elevation model lives in that object. Baselines register their own factory
with ``register_method`` (gpnav/evaluation/baselines.py); a factory is called as
``factory(cfg, context)`` with the ``MethodContext`` of the trial.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.errors import ConfigError
from gpnav.grid import world_to_map_xy
from gpnav.ingest.scan import Scan
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.rrt_star import PlanResult
from gpnav.simulation.terrain import Terrain


@dataclass
class MethodContext:
    """What a trial tells a method beyond each scan (fixed frame, m): the ground-truth terrain
    (for the oracle, and the extent of a global map), the start and the final goal."""

    terrain: Terrain | None = None
    start_xy: tuple[float, float] | None = None
    goal_xy: tuple[float, float] | None = None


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
        from gpnav.errors import FitError, InputError
        from gpnav.mapping.pipeline import map_scan
        from gpnav.planning.rrt_star import plan_path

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
        plan = plan_path(
            local_map,
            goal_xy_map,
            self.cfg.planner,
            self.cfg.robot,
            start_xy=(0.0, 0.0),
            seed=seed,
            visited_xy=visited,
        )
        return MethodStep(local_map, plan, t1 - t0, time.perf_counter() - t1)


MethodFactory = Callable[[GpnavConfig, MethodContext], Method]
METHODS: dict[str, MethodFactory] = {"gp-rrt": GpRrtMethod}


def register_method(name: str, factory: MethodFactory) -> None:
    """Make ``factory(cfg, context)`` available to trials as ``name``."""
    METHODS[name] = factory


def make_method(name: str, cfg: GpnavConfig, context: MethodContext | None = None) -> Method:
    """A fresh method object called ``name`` for one trial."""
    if name not in METHODS:
        raise ConfigError(f"unknown method {name!r} (known: {', '.join(sorted(METHODS))})")
    return METHODS[name](cfg, context if context is not None else MethodContext())


from gpnav.evaluation import baselines as _baselines  # noqa: E402, F401  (registers them)
