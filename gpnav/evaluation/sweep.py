"""A parameter sweep (``gpnav sweep SWEEP.yaml``): every combination of a grid of configuration
values, over tasks, methods and localisations, each an ordinary trial folder.

The sweep file (YAML), one block::

    tasks: [T3, T4]
    methods: [gp-rrt, putn-like]   # optional, [gp-rrt] by default
    n: 10                          # trials a combination, seeds seed .. seed + n - 1
    seed: 0                        # optional, 0 by default
    localization: gt               # optional, gt by default; or a list, [gt, noisy]
    # instead of tasks, a terrain file (as gpnav trial --terrain) with a start and a goal:
    # terrain: dem.npz             # relative to the sweep file
    # start: [-2, -1]
    # goal: [5, 3]
    # apron: 0                     # optional, as gpnav trial --apron
    # preset: A                    # optional, as gpnav trial --preset
    # name: custom                 # optional, the terrain's name in folders and tables
    grid:                          # configuration keys as section.key: the values to try
      planner.tau_crit: [0.5, 0.6, 0.7]
      sgp.inducing_points: [150, 300]

or several: ``blocks:`` a list of such blocks, each with its own tasks (or terrain), methods,
localisation, n, seed and grid; keys beside ``blocks`` (methods, n, seed, localization, grid)
are every block's defaults. A block whose terrain file is absent is skipped (``Sweep.skipped``
says so in one line); a one-block file without its terrain is an error.

Every key and every value is checked (against ``gpnav.config``) before anything runs. The
combination (task, method, localisation, values) runs with the environment's presets under the
grid's values; ``SWEEP_COLUMNS`` are the columns of the sweep's table after one column per grid
key.
"""

from __future__ import annotations

import itertools
import math
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gpnav.config import GpnavConfig, merge
from gpnav.errors import ConfigError, GpnavError
from gpnav.evaluation.scenario import Scenario

BLOCK_KEYS = (
    "tasks",
    "terrain",
    "start",
    "goal",
    "apron",
    "preset",
    "name",
    "methods",
    "n",
    "seed",
    "localization",
    "grid",
)
SWEEP_KEYS = BLOCK_KEYS  # a file of one block
DEFAULT_KEYS = ("methods", "n", "seed", "localization", "grid")  # beside ``blocks``
DEFAULTS = "defaults"  # the folder of a combination without grid values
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
class Block:
    """One checked block; ``grid`` maps ``section.key`` to its values, in file order."""

    tasks: list[str]
    methods: list[str]
    n: int
    seed: int = 0
    localizations: list[str] = field(default_factory=lambda: ["gt"])
    grid: dict[str, list[Any]] = field(default_factory=dict)
    terrain: Path | None = None  # with start_xy and goal_xy instead of tasks
    start_xy: tuple[float, float] | None = None
    goal_xy: tuple[float, float] | None = None
    apron_m: float = 0.0
    preset: str | None = None

    def combinations(self, index: int = 0) -> list[Combination]:
        """Task-major, then localisation, method and the grid's values (the last key fastest)."""
        keys = list(self.grid)
        values = list(itertools.product(*(self.grid[k] for k in keys)))
        return [
            Combination(
                task, method, loc, dict(zip(keys, v, strict=True)), self.n, self.seed, index
            )
            for task in self.tasks
            for loc in self.localizations
            for method in self.methods
            for v in values
        ]

    def distance_m(self, task: str) -> float:
        """The straight line from the task's (or the terrain's) start to its goal."""
        from gpnav.simulation.environments import task as get_task

        if self.terrain is not None:
            start, goal = self.start_xy, self.goal_xy
        else:
            start, goal = get_task(task).start_xy, get_task(task).goal_xy
        return math.dist(start, goal)


@dataclass
class Combination:
    """One trial folder of a sweep: ``task`` is the task's name or a terrain block's name."""

    task: str
    method: str
    localization: str
    values: dict[str, Any]
    n: int = 1
    seed: int = 0
    block: int = 0  # its block's index in ``Sweep.blocks``

    def overrides(self) -> dict[str, Any]:
        """The grid's values (and the localisation) as nested configuration overrides."""
        out: dict[str, Any] = {"trial": {"localization": self.localization}}
        for key, value in self.values.items():
            section, name = key.split(".", 1)
            out.setdefault(section, {})[name] = value
        return out

    def folder_parts(self) -> tuple[str, str]:
        """``(<task>-<method>[-<localisation>], <key>=<value>_...)``: its folder in the sweep's."""
        suffix = "" if self.localization == "gt" else f"-{self.localization}"
        name = "_".join(f"{k}={_fmt(v)}" for k, v in self.values.items()) or DEFAULTS
        return f"{self.task}-{self.method}{suffix}", name


def _fmt(value: Any) -> str:
    return str(value).replace("/", "-").replace(" ", "")


@dataclass
class Sweep:
    """A checked sweep file: its blocks, and a line for each block skipped (no terrain)."""

    path: Path
    blocks: list[Block]
    skipped: list[str] = field(default_factory=list)

    @property
    def grid_keys(self) -> list[str]:
        """Every block's grid keys, in file order (the first columns of sweep.csv)."""
        return list(dict.fromkeys(k for b in self.blocks for k in b.grid))

    def combinations(self) -> list[Combination]:
        """Block by block, in file order."""
        return [c for i, b in enumerate(self.blocks) for c in b.combinations(i)]

    def scenario(self, combo: Combination) -> Scenario:
        """The combination's task (or terrain), with its environment's presets under the grid."""
        from gpnav.evaluation.scenario import resolve_scenario

        block = self.blocks[combo.block]
        if block.terrain is None:
            return resolve_scenario(task=combo.task, overrides=combo.overrides())
        scenario = resolve_scenario(
            terrain_path=block.terrain,
            start_xy=block.start_xy,
            goal_xy=block.goal_xy,
            overrides=combo.overrides(),
            apron_m=block.apron_m,
            preset=block.preset,
        )
        scenario.label = combo.task  # the block's name ("custom" by default), Table I's task
        return scenario


def _fail(path: Path, message: str) -> ConfigError:
    return ConfigError(f"{path}: {message}")


def _names(where: str, data: dict[str, Any], key: str, default: list[Any] | None) -> list[str]:
    value = data.get(key, default)
    if value is None:
        raise ConfigError(f"{where}'{key}' is missing")
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise ConfigError(
            f"{where}'{key}' must be a name or a non-empty list of names, got {value!r}"
        )
    return value


def _int(where: str, data: dict[str, Any], key: str, default: int | None, low: int) -> int:
    value = data.get(key, default)
    if value is None:
        raise ConfigError(f"{where}'{key}' is missing")
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ConfigError(f"{where}'{key}' must be a whole number >= {low}, got {value!r}")
    return value


def _xy(where: str, data: dict[str, Any], key: str) -> tuple[float, float]:
    value = data.get(key)
    ok = isinstance(value, list) and len(value) == 2
    if not ok or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value):
        raise ConfigError(f"{where}'{key}' must be [x, y] in m, got {value!r}")
    return float(value[0]), float(value[1])


def _unknown(where: str, data: dict[str, Any], known: tuple[str, ...]) -> None:
    unknown = sorted(str(k) for k in set(data) - set(known))
    if unknown:
        raise ConfigError(f"{where}unknown key {unknown[0]!r} (known: {', '.join(known)})")


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file; ``ConfigError`` (one line naming the file) on any problem."""
    from gpnav.config import read_config_file

    path = Path(path)
    if path.suffix.lower() not in (".yaml", ".yml"):
        raise _fail(path, "a sweep file must be YAML (.yaml or .yml)")
    data = read_config_file(path)
    try:
        if "blocks" not in data:
            _unknown("", data, SWEEP_KEYS)
            return Sweep(path, [_block(path, "", data, strict=True)])
        _unknown("", data, ("blocks", *DEFAULT_KEYS))
        items = data["blocks"]
        if not isinstance(items, list) or not items:
            raise ConfigError("'blocks' must be a non-empty list of blocks")
        defaults = {k: data[k] for k in DEFAULT_KEYS if k in data}
        blocks, skipped = [], []
        for i, item in enumerate(items):
            where = f"blocks[{i}]: "
            if not isinstance(item, dict):
                raise ConfigError(f"{where}a block is a table of keys, got {item!r}")
            _unknown(where, item, BLOCK_KEYS)
            grid = {**(defaults.get("grid") or {}), **(item.get("grid") or {})}
            merged = {**defaults, **item, "grid": grid}
            block = _block(path, where, merged, strict=False)
            if isinstance(block, str):
                skipped.append(f"{path}: {where}{block}")
            else:
                blocks.append(block)
        if not blocks:
            raise ConfigError("every block was skipped: nothing to run")
        sweep = Sweep(path, blocks, skipped)
        _check_folders(sweep)
        return sweep
    except ConfigError as exc:
        raise _fail(path, str(exc)) from None


def _block(path: Path, where: str, data: dict[str, Any], strict: bool) -> Block | str:
    """One block of ``data``; with ``strict`` False, the line saying why it is skipped (its
    terrain file is absent) instead."""
    from gpnav.config import LocalizationMode
    from gpnav.evaluation.methods import check_method
    from gpnav.simulation.environments import ENV_PRESETS
    from gpnav.simulation.environments import task as get_task

    terrain = start = goal = None
    apron, preset = 0.0, None
    if "terrain" in data:
        if "tasks" in data:
            raise ConfigError(f"{where}give either 'tasks' or 'terrain' (with 'start' and 'goal')")
        if not isinstance(data["terrain"], str):
            raise ConfigError(f"{where}'terrain' must be a file name, got {data['terrain']!r}")
        name = data.get("name", "custom")
        if not isinstance(name, str) or not name or not all(c.isalnum() or c in "-_" for c in name):
            raise ConfigError(f"{where}'name' must be letters, digits, - and _, got {name!r}")
        terrain = (path.parent / data["terrain"]).resolve()
        start, goal = _xy(where, data, "start"), _xy(where, data, "goal")
        apron = data.get("apron", 0.0)
        if isinstance(apron, bool) or not isinstance(apron, int | float) or not 0 <= apron <= 200:
            raise ConfigError(f"{where}'apron' must be a number of m in 0..200, got {apron!r}")
        preset = data.get("preset")
        if preset is not None and (
            not isinstance(preset, str) or preset.upper() not in ENV_PRESETS
        ):
            known = ", ".join(ENV_PRESETS)
            raise ConfigError(f"{where}'preset' must be one of {known}, got {preset!r}")
        preset = preset.upper() if preset is not None else None
        tasks = [name]
    else:
        for key in ("start", "goal", "apron", "preset", "name"):
            if key in data:
                raise ConfigError(f"{where}'{key}' goes with 'terrain'; a task has its own")
        tasks = list(dict.fromkeys(t.strip().upper() for t in _names(where, data, "tasks", None)))
        for name in tasks:
            try:
                get_task(name)
            except GpnavError as exc:
                raise ConfigError(f"{where}tasks: {exc}") from None
    methods = _names(where, data, "methods", ["gp-rrt"])
    for name in methods:
        check_method(name, f"{where}methods")
    n = _int(where, data, "n", None, 1)
    seed = _int(where, data, "seed", 0, 0)
    localizations = _names(where, data, "localization", ["gt"])
    for loc in localizations:
        if loc not in typing.get_args(LocalizationMode):
            raise ConfigError(f"{where}'localization' must be gt or noisy, got {loc!r}")
    if terrain is None:
        bases = [
            merge(GpnavConfig(), ENV_PRESETS[e]) for e in sorted({get_task(t).env for t in tasks})
        ]
    else:
        bases = [merge(GpnavConfig(), ENV_PRESETS[preset]) if preset else GpnavConfig()]
    grid = _grid(where, data.get("grid", {}) or {}, bases)
    if terrain is not None and not terrain.exists():
        missing = f"terrain: no such file or folder {str(terrain)!r}"
        if strict:
            raise ConfigError(f"{where}{missing}")
        return f"{tasks[0]}: {missing}; skipped"
    return Block(
        tasks,
        list(dict.fromkeys(methods)),
        n,
        seed,
        list(dict.fromkeys(localizations)),
        grid,
        terrain,
        start,
        goal,
        float(apron),
        preset,
    )


def _grid(where: str, grid_in: Any, bases: list[GpnavConfig]) -> dict[str, list[Any]]:
    """The checked grid: every value merged into every base configuration."""
    if not isinstance(grid_in, dict):
        raise ConfigError(
            f"{where}'grid' must be a table of section.key: [values], got {grid_in!r}"
        )
    grid: dict[str, list[Any]] = {}
    for key, values in grid_in.items():
        at = f"{where}grid.{key}"
        if not isinstance(key, str) or key.count(".") != 1:
            raise ConfigError(f"{at}: a grid key is section.key, e.g. planner.tau_crit")
        if key == "trial.localization":
            raise ConfigError(f"{at}: give the localisation as 'localization'")
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{at}: expected a non-empty list of values, got {values!r}")
        section, name = key.split(".")
        for value in values:
            for base in bases:
                try:
                    merge(base, {section: {name: value}})
                except ConfigError as exc:
                    raise ConfigError(f"{where}grid: {exc}".replace("config.", "")) from None
        grid[key] = values
    return grid


def _check_folders(sweep: Sweep) -> None:
    """ConfigError when two combinations would share a trial folder."""
    seen: dict[tuple[str, str], int] = {}
    for combo in sweep.combinations():
        parts = combo.folder_parts()
        if parts in seen and seen[parts] != combo.block:
            raise ConfigError(
                f"blocks[{seen[parts]}] and blocks[{combo.block}] both run {'/'.join(parts)} "
                "(the same task, method, localisation and values); merge them or give a terrain "
                "block a 'name'"
            )
        seen[parts] = combo.block
