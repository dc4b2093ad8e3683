"""A parameter sweep (``gpnav sweep SWEEP.yaml``): every combination of a grid of configuration
values, over tasks and methods, each an ordinary trial folder.

The sweep file (YAML)::

    tasks: [T3, T4]
    methods: [gp-rrt, putn-like]   # optional, [gp-rrt] by default
    n: 10                          # trials a combination, seeds seed .. seed + n - 1
    seed: 0                        # optional, 0 by default
    localization: gt               # optional, gt by default
    # instead of tasks, a terrain file (as gpnav trial --terrain) with a start and a goal:
    # terrain: dem.npz
    # start: [-2, -1]
    # goal: [5, 3]
    grid:                          # configuration keys as section.key: the values to try
      planner.tau_crit: [0.5, 0.6, 0.7]
      sgp.inducing_points: [150, 300]

Every key and every value is checked (against ``gpnav.config``) before anything runs. The
combination (task, method, values) runs with the environment's presets under the grid's values;
``SWEEP_COLUMNS`` are the columns of the sweep's table after one column per grid key.
"""

from __future__ import annotations

import itertools
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gpnav.config import GpnavConfig, merge
from gpnav.errors import ConfigError, GpnavError
from gpnav.evaluation.scenario import Scenario

SWEEP_KEYS = ("tasks", "terrain", "start", "goal", "methods", "n", "seed", "localization", "grid")
SWEEP_COLUMNS = (
    "task",
    "method",
    "localization",
    "trials",
    "success_rate",
    "path_length_mean",
    "length_over_oracle",
    "v_avg",
    "max_roll",
    "max_pitch",
    "wall_time_s",
)


@dataclass
class Sweep:
    """A checked sweep file; ``grid`` maps ``section.key`` to its values, in file order."""

    path: Path
    tasks: list[str]
    methods: list[str]
    n: int
    seed: int = 0
    localization: str = "gt"
    grid: dict[str, list[Any]] = field(default_factory=dict)
    terrain: Path | None = None  # with start_xy and goal_xy instead of tasks ("custom")
    start_xy: tuple[float, float] | None = None
    goal_xy: tuple[float, float] | None = None

    def scenario(self, combo: Combination) -> Scenario:
        """The combination's task (or terrain), with its environment's presets under the grid."""
        from gpnav.evaluation.scenario import resolve_scenario

        if self.terrain is not None:
            return resolve_scenario(
                terrain_path=self.terrain,
                start_xy=self.start_xy,
                goal_xy=self.goal_xy,
                overrides=combo.overrides(),
            )
        return resolve_scenario(task=combo.task, overrides=combo.overrides())

    def combinations(self) -> list[Combination]:
        """Task-major, then method, then the grid's values (the last key fastest)."""
        keys = list(self.grid)
        values = list(itertools.product(*(self.grid[k] for k in keys)))
        return [
            Combination(task, method, self.localization, dict(zip(keys, v, strict=True)))
            for task in self.tasks
            for method in self.methods
            for v in values
        ]


@dataclass
class Combination:
    """One trial folder of a sweep."""

    task: str
    method: str
    localization: str
    values: dict[str, Any]

    def overrides(self) -> dict[str, Any]:
        """The grid's values (and the localisation) as nested configuration overrides."""
        out: dict[str, Any] = {"trial": {"localization": self.localization}}
        for key, value in self.values.items():
            section, name = key.split(".", 1)
            out.setdefault(section, {})[name] = value
        return out


def _fail(path: Path, message: str) -> ConfigError:
    return ConfigError(f"{path}: {message}")


def _list(path: Path, data: dict[str, Any], key: str, default: list[Any] | None) -> list[Any]:
    value = data.get(key, default)
    if value is None:
        raise _fail(path, f"'{key}' is missing")
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise _fail(path, f"'{key}' must be a name or a non-empty list of names, got {value!r}")
    return value


def _int(path: Path, data: dict[str, Any], key: str, default: int | None, low: int) -> int:
    value = data.get(key, default)
    if value is None:
        raise _fail(path, f"'{key}' is missing")
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise _fail(path, f"'{key}' must be a whole number >= {low}, got {value!r}")
    return value


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; ``ConfigError`` (one line naming the file) on any problem."""
    from gpnav.config import LocalizationMode, read_config_file
    from gpnav.evaluation.methods import check_method
    from gpnav.simulation.environments import ENV_PRESETS
    from gpnav.simulation.environments import task as get_task

    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise _fail(path, "a sweep file must be YAML (.yaml or .yml)")
    data = read_config_file(path)
    unknown = sorted(set(data) - set(SWEEP_KEYS))
    if unknown:
        raise _fail(path, f"unknown key {unknown[0]!r} (known: {', '.join(SWEEP_KEYS)})")
    terrain = start = goal = None
    if "terrain" in data:
        if "tasks" in data:
            raise _fail(path, "give either 'tasks' or 'terrain' (with 'start' and 'goal')")
        if not isinstance(data["terrain"], str):
            raise _fail(path, f"'terrain' must be a file name, got {data['terrain']!r}")
        terrain = (path.parent / data["terrain"]).resolve()
        if not terrain.exists():
            raise _fail(path, f"terrain: no such file or folder {str(terrain)!r}")
        start, goal = _xy(path, data, "start"), _xy(path, data, "goal")
        tasks = ["custom"]
    else:
        for key in ("start", "goal"):
            if key in data:
                raise _fail(path, f"'{key}' goes with 'terrain'; a task has its own")
        tasks = [t.strip().upper() for t in _list(path, data, "tasks", None)]
        for name in tasks:
            try:
                get_task(name)
            except GpnavError as exc:
                raise _fail(path, f"tasks: {exc}") from None
    envs = sorted({get_task(t).env for t in tasks}) if terrain is None else [None]
    methods = _list(path, data, "methods", ["gp-rrt"])
    for name in methods:
        check_method(name, f"{path}: methods")
    n = _int(path, data, "n", None, 1)
    seed = _int(path, data, "seed", 0, 0)
    localization = data.get("localization", "gt")
    if localization not in typing.get_args(LocalizationMode):
        raise _fail(path, f"'localization' must be gt or noisy, got {localization!r}")
    grid_in = data.get("grid", {}) or {}
    if not isinstance(grid_in, dict):
        raise _fail(path, f"'grid' must be a table of section.key: [values], got {grid_in!r}")
    grid: dict[str, list[Any]] = {}
    for key, values in grid_in.items():
        where = f"grid.{key}"
        if not isinstance(key, str) or key.count(".") != 1:
            raise _fail(path, f"{where}: a grid key is section.key, e.g. planner.tau_crit")
        if key == "trial.localization":
            raise _fail(path, f"{where}: give the localisation as 'localization'")
        if not isinstance(values, list) or not values:
            raise _fail(path, f"{where}: expected a non-empty list of values, got {values!r}")
        section, name = key.split(".")
        for value in values:
            for env in envs:
                base = GpnavConfig() if env is None else merge(GpnavConfig(), ENV_PRESETS[env])
                try:
                    merge(base, {section: {name: value}})
                except ConfigError as exc:
                    raise _fail(path, f"grid: {exc}".replace("config.", "")) from None
        grid[key] = values
    return Sweep(path, tasks, methods, n, seed, localization, grid, terrain, start, goal)


def _xy(path: Path, data: dict[str, Any], key: str) -> tuple[float, float]:
    value = data.get(key)
    ok = isinstance(value, list) and len(value) == 2
    if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise _fail(path, f"'{key}' must be [x, y] in m, got {value!r}")
    return float(value[0]), float(value[1])
