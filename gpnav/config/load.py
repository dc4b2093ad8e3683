"""Loading a configuration: files and flags overlaid on the defaults, every key known, every
value checked.
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
import typing
from pathlib import Path
from typing import Any, Literal

from gpnav.config.fields import Limit
from gpnav.config.sections import GpnavConfig, RobotName, RobotProfile, section_types
from gpnav.errors import ConfigError

MAX_GRID_CELLS = 2000  # cells along one side of the local map (4 million cells at most)
MAX_RAYS = 10_000_000  # lidar.beams x lidar.azimuth_samples

# Every numeric setting, section.key -> its range, read from the fields. A number outside (or
# NaN, inf) is refused when the configuration loads, with the limit in the message.
LIMITS: dict[str, Limit] = {
    f"{key}.{f.name}": f.metadata["limit"]
    for key, cls in section_types()
    for f in dataclasses.fields(cls)
    if "limit" in f.metadata
}

# Pairs of settings where the first must be below the second.
ORDERED = (
    ("preprocess.min_range_m", "preprocess.max_range_m"),
    ("preprocess.z_min_m", "preprocess.z_max_m"),
    ("lidar.min_range_m", "lidar.max_range_m"),
)

# The checks across keys besides ``ORDERED``, as docs/configuration.md states them.
ACROSS_KEYS = (
    f"`grid.width_m` and `grid.height_m` over `grid.resolution_m`: 2 to {MAX_GRID_CELLS} cells",
    "`baselines.plane_window_cells`: odd",
    f"`lidar.beams` x `lidar.azimuth_samples`: at most {MAX_RAYS:,} rays",
)


def _ordered(cfg: GpnavConfig, low: str, high: str) -> None:
    a, b = (getattr(getattr(cfg, k.split(".")[0]), k.split(".")[1]) for k in (low, high))
    if not a < b:
        raise ConfigError(f"config.{low} ({a:g}) must be below config.{high} ({b:g})")


def validate(cfg: GpnavConfig) -> GpnavConfig:
    """Check every numeric setting against ``LIMITS`` and the few that depend on each other.

    Raises ``ConfigError`` naming the key, the value and the limit; returns ``cfg``.
    """
    for key, limit in LIMITS.items():
        section, name = key.split(".")
        value = getattr(getattr(cfg, section), name)
        if not limit.holds(value):
            raise ConfigError(f"config.{key}: must be {limit.describe()}, got {value!r}")
    for low, high in ORDERED:
        _ordered(cfg, low, high)
    g = cfg.grid
    for side in ("width_m", "height_m"):
        cells = getattr(g, side) / g.resolution_m
        if not 2 <= round(cells) <= MAX_GRID_CELLS:
            raise ConfigError(
                f"config.grid.{side} / grid.resolution_m: the local map must be 2 to "
                f"{MAX_GRID_CELLS} cells a side, got {cells:.6g}"
            )
    window = cfg.baselines.plane_window_cells
    if window % 2 == 0:
        raise ConfigError(f"config.baselines.plane_window_cells: must be odd, got {window}")
    rays = cfg.lidar.beams * cfg.lidar.azimuth_samples
    if rays > MAX_RAYS:
        raise ConfigError(
            f"config.lidar.beams x lidar.azimuth_samples: at most {MAX_RAYS:,} rays, got {rays:,}"
        )
    return cfg


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(value: Any, tp: Any, where: str) -> Any:
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise ConfigError(f"{where}: expected a table, got {value!r}")
        return from_dict(tp, value, where)
    if origin is Literal:
        choices = typing.get_args(tp)
        if not isinstance(value, str) or value not in choices:
            raise ConfigError(f"{where}: must be one of {', '.join(choices)}, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{where}: expected a number, got {value!r}")
        try:
            return float(value)
        except OverflowError:
            raise ConfigError(f"{where}: number out of range, got {value!r}") from None
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{where}: expected an integer, got {value!r}")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{where}: expected true or false, got {value!r}")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{where}: expected a string, got {value!r}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(value, args[0], where)
    if origin in (list, tuple):
        return origin(value)
    return value


def from_dict(cls: type, data: dict[str, Any], where: str = "config") -> Any:
    """Build dataclass ``cls`` from ``data``, rejecting unknown keys."""
    types_ = _field_types(cls)
    unknown = sorted((k for k in data if k not in types_), key=repr)
    if unknown:
        raise ConfigError(
            f"{where}: unknown key {unknown[0]!r} (known: {', '.join(sorted(types_))})"
        )
    kwargs = {k: _coerce(v, types_[k], f"{where}.{k}") for k, v in data.items()}
    return cls(**kwargs)


def merge(base: Any, overrides: dict[str, Any], where: str = "config") -> Any:
    """A copy of dataclass ``base`` with nested ``overrides`` applied (unknown keys rejected)."""
    types_ = _field_types(type(base))
    changes: dict[str, Any] = {}
    for key, value in overrides.items():
        if not isinstance(key, str) or key not in types_:
            raise ConfigError(f"{where}: unknown key {key!r} (known: {', '.join(sorted(types_))})")
        current = getattr(base, key)
        if dataclasses.is_dataclass(current) and isinstance(value, dict):
            changes[key] = merge(current, value, f"{where}.{key}")
        else:
            changes[key] = _coerce(value, types_[key], f"{where}.{key}")
    return dataclasses.replace(base, **changes)


# What each robot profile changes in RobotProfile's (Husky's) defaults.
ROBOT_PROFILES: dict[str, dict[str, Any]] = {
    "husky": {},
    "jackal": {
        "name": "jackal",
        "length_m": 0.508,
        "width_m": 0.430,
        "sensor_height_m": 0.45,
        "footprint_cells": 3,
        "planner_footprint_cells": 3,
        "slope_crit_rad": 0.35,
        "flatness_crit_rad": 0.35,
        "step_crit_m": 0.12,
        "roll_limit_rad": 0.45,
        "pitch_limit_rad": 0.6,
    },
}


def robot_profile(name: str) -> RobotProfile:
    """The named robot profile (``husky`` or ``jackal``)."""
    if name not in ROBOT_PROFILES:
        raise ConfigError(f"unknown robot profile {name!r} (known: {', '.join(ROBOT_PROFILES)})")
    return merge(RobotProfile(), ROBOT_PROFILES[name], "robot")


def read_config_file(path: str | Path) -> dict[str, Any]:
    """Parse a YAML or TOML file into a plain dict."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: no such configuration file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    suffix = path.suffix.lower()
    if suffix not in (".toml", ".yaml", ".yml"):
        raise ConfigError(f"{path}: configuration must be .yaml, .yml or .toml")
    import yaml

    try:
        data = tomllib.loads(text) if suffix == ".toml" else yaml.safe_load(text) or {}
    except (tomllib.TOMLDecodeError, yaml.YAMLError, ValueError, RecursionError) as exc:
        first = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise ConfigError(f"{path}: cannot parse: {first}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: top level must be a table")
    return data


def load_config(
    path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    base: GpnavConfig | None = None,
) -> GpnavConfig:
    """Defaults, then the robot profile named in the file (``robot.name``), then the file, then
    ``overrides`` (from flags); every value checked (``validate``)."""
    cfg = base if base is not None else GpnavConfig()
    layers = [read_config_file(path)] if path is not None else []
    if overrides:
        layers.append(overrides)
    for layer in layers:
        robot = layer.get("robot")
        if isinstance(robot, dict) and "name" in robot:
            name = _coerce(robot["name"], RobotName, "config.robot.name")
            cfg = dataclasses.replace(cfg, robot=robot_profile(name))
        cfg = merge(cfg, layer)
    return validate(cfg)


def to_dict(cfg: Any) -> dict[str, Any]:
    """The configuration as a plain dict, for JSON outputs."""
    return dataclasses.asdict(cfg)
