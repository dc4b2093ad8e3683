"""Navigation methods a trial can run: the built-in table ``METHODS`` and installed packages'.

A method turns one scan and the goal (map frame) into a ``MethodStep``: the local map it built
and the plan on it (the interface: ``gpnav.evaluation.method_step``, docs/methods.md). A trial
makes one method object per trial (``make_method``), so state such as the warm-started elevation
model lives in that object. The table lists the paper's method (``gp-rrt``, here) and the
baselines (gpnav/evaluation/baselines.py). Other packages add methods through the entry-point
group ``gpnav.methods`` (``name = "module:factory"``); a built-in name cannot be taken. Every
factory is called as ``factory(cfg, context)`` with the ``MethodContext`` of the trial.
``check_method`` is the one check of a method name; ``method_infos`` lists them all.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache
from importlib.metadata import EntryPoint, entry_points

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.errors import ConfigError
from gpnav.evaluation.baselines import GridRrtMethod, OracleMethod, PutnLikeMethod, path_plan
from gpnav.evaluation.method_step import Method, MethodContext, MethodStep
from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav.ingest.scan import Scan

__all__ = [
    "ENTRY_POINT_GROUP",
    "METHODS",
    "Method",
    "MethodContext",
    "MethodInfo",
    "MethodStep",
    "check_method",
    "make_method",
    "method_infos",
    "path_plan",
]


class GpRrtMethod:
    """The paper's method: the SGP map of ``gpnav map`` and the RRT* of ``gpnav plan``."""

    name = "gp-rrt"

    def __init__(self, cfg: GpnavConfig, context: MethodContext | None = None) -> None:
        from gpnav.mapping.memory import PointMemory
        from gpnav.mapping.sgp import SGPElevationMap
        from gpnav.planning.cost_to_go import ObstacleMemory

        self.cfg = cfg
        self.obstacles = ObstacleMemory()  # what the sub-goal's remaining distance goes round
        self.model = SGPElevationMap(cfg.sgp)  # warm-starts from frame to frame
        self.memory = PointMemory(cfg.preprocess.memory_scans)
        self.visited: list[np.ndarray] = []  # sensor positions of past scans, fixed frame

    def remember(self, scan: Scan) -> None:
        """Keep a scan that makes no map in the point memory (the blind disc's later view)."""
        from gpnav.ingest.preprocess import preprocess

        if scan.pose is not None:
            self.memory.add(preprocess(scan, self.cfg.preprocess, self.cfg.grid), scan.pose)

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
        visited, goal_cost = None, None
        planner, robot = self.cfg.planner, self.cfg.robot
        if scan.pose is not None:
            if planner.subgoal_rule == "cost_to_go":
                self.obstacles.add(local_map, planner.tau_crit)
                goal_world = map_to_world_xy(np.asarray(goal_xy_map, dtype=float), scan.pose)
                goal_cost = self.obstacles.goal_cost(goal_world, scan.pose)
            if self.visited:
                visited = world_to_map_xy(np.asarray(self.visited), scan.pose)
            self.visited.append(np.asarray(scan.pose[:2], dtype=float))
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
            goal_cost=goal_cost,
        )
        return MethodStep(local_map, plan, t1 - t0, time.perf_counter() - t1)


MethodFactory = Callable[[GpnavConfig, MethodContext], Method]
METHODS: dict[str, MethodFactory] = {
    "gp-rrt": GpRrtMethod,
    "grid-rrt": GridRrtMethod,
    "putn-like": PutnLikeMethod,
    "oracle": OracleMethod,
}


ENTRY_POINT_GROUP = "gpnav.methods"


@dataclass(frozen=True)
class MethodInfo:
    """A method as ``gpnav trial --list-methods`` shows it: ``source`` is "built-in" or the
    installed package (name and version) with its entry point; ``note`` says why it is unusable."""

    name: str
    source: str
    summary: str
    note: str = ""


def _summary(obj: object) -> str:
    doc = (getattr(obj, "__doc__", None) or "").strip()
    return doc.splitlines()[0].replace("``", "") if doc else ""


@cache
def _installed() -> list[EntryPoint]:
    """The entry points of ``ENTRY_POINT_GROUP`` in the environment, by name (read once a
    process: every trial's method is made through them)."""
    return sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda ep: ep.name)


def _source(ep: EntryPoint) -> str:
    dist = ep.dist
    package = f"{dist.name} {dist.version}" if dist is not None else "unknown package"
    return f"{package} ({ep.value})"


def _plugin(name: str) -> EntryPoint | None:
    return next((ep for ep in _installed() if ep.name == name and name not in METHODS), None)


def _load(ep: EntryPoint) -> MethodFactory:
    """The factory an entry point names; ``ConfigError`` (one line) when it does not load."""
    try:
        factory = ep.load()
    except Exception as exc:  # a broken package is the user's input: one line, not a traceback
        raise ConfigError(
            f"method {ep.name!r} from {_source(ep)} does not load: {type(exc).__name__}: {exc}"
        ) from None
    if not callable(factory):
        raise ConfigError(f"method {ep.name!r} from {_source(ep)} is not callable")
    return factory


def method_infos() -> list[MethodInfo]:
    """Every method: the built-in ones, then the installed ones by name."""
    out = [MethodInfo(name, "built-in", _summary(f)) for name, f in METHODS.items()]
    for ep in _installed():
        if ep.name in METHODS:
            out.append(MethodInfo(ep.name, _source(ep), "", "ignored: a built-in has this name"))
            continue
        try:
            out.append(MethodInfo(ep.name, _source(ep), _summary(_load(ep))))
        except ConfigError as exc:
            out.append(MethodInfo(ep.name, _source(ep), "", str(exc)))
    return out


def method_source(name: str) -> str:
    """The package (name, version, entry point) that provides ``name``, or "built-in"."""
    ep = _plugin(name)
    return "built-in" if ep is None else _source(ep)


def _factory(name: str, where: str = "") -> MethodFactory:
    """The factory of a built-in method or of an installed one that loads; else ConfigError,
    ``where`` prefixing its message."""
    if name in METHODS:
        return METHODS[name]
    prefix = f"{where}: " if where else ""
    ep = _plugin(name)
    if ep is None:
        known = [*METHODS, *(e.name for e in _installed() if e.name not in METHODS)]
        raise ConfigError(f"{prefix}unknown method {name!r} (known: {', '.join(known)})")
    try:
        return _load(ep)
    except ConfigError as exc:
        raise ConfigError(f"{prefix}{exc}") from None


def check_method(name: str, where: str = "") -> None:
    """ConfigError unless ``name`` is a built-in method or an installed one that loads;
    ``where`` prefixes the message."""
    _factory(name, where)


def make_method(name: str, cfg: GpnavConfig, context: MethodContext | None = None) -> Method:
    """A fresh method object called ``name`` for one trial."""
    return _factory(name)(cfg, context if context is not None else MethodContext())
