"""What a trial run drives on: terrain, start, goal and the configuration that goes with them.

Resolves the user's choice (a task, an environment, a terrain file, explicit start and goal) into
one ``Scenario``, with the environment's presets under the user's configuration. ``preset`` applies
environment A's or B's preset (critical values, tau_crit, iterations, replanning distance, speed
limit) to any terrain, a loaded one included; an environment brings its own preset by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gpnav.config import GpnavConfig, load_config, merge
from gpnav.errors import InputError
from gpnav.simulation.terrain import Terrain


@dataclass
class Scenario:
    """``env`` is "A"/"B" (then ``terrain`` is None: workers build it) or None for a loaded
    ``terrain``; ``label`` is the task name or "custom"; ``where`` names the terrain."""

    cfg: GpnavConfig
    start_xy: tuple[float, float]
    goal_xy: tuple[float, float]
    env: str | None
    terrain: Terrain | None
    label: str
    where: str
    terrain_path: Path | None = None
    apron_m: float = 0.0
    preset: str | None = None  # the environment preset under the configuration ("A", "B")
    terrain_options: dict[str, float] | None = None  # resolution_m, height_scale given

    def default_dir(self, method: str = "gp-rrt") -> Path:
        """``reports/trial-<where>-<label>``, suffixed ``-<method>[-<localisation>]`` for all
        but gp-rrt with ground truth: one folder per (env, task, method, localisation)."""
        return run_folder(Path("reports") / f"trial-{self.where}-{self.label}", method, self.cfg)


def run_folder(base: Path, method: str, cfg: GpnavConfig) -> Path:
    """``base`` for gp-rrt with ground-truth localisation, else ``base-<method>[-<loc>]``."""
    localization = cfg.trial.localization
    suffix = ("" if method == "gp-rrt" else f"-{method}") + (
        "" if localization == "gt" else f"-{localization}"
    )
    return base.with_name(base.name + suffix) if suffix else base


def resolve_scenario(
    task: str | None = None,
    env: str | None = None,
    terrain_path: str | Path | None = None,
    start_xy: tuple[float, float] | None = None,
    goal_xy: tuple[float, float] | None = None,
    config_path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
    apron_m: float = 0.0,
    preset: str | None = None,
    terrain_resolution_m: float | None = None,
    height_scale: float | None = None,
) -> Scenario:
    """The scenario a user asked for; ``InputError`` when the choice does not add up.

    ``apron_m`` extends a loaded terrain with its border heights (see ``load_terrain``);
    ``preset`` ("A" or "B") the environment preset to apply (default: the environment's own, none
    for a loaded terrain); ``terrain_resolution_m`` the raster cell of a mesh or LAS/LAZ terrain
    (0.1 m by default) and the cell size of a .npy or .png DEM; ``height_scale`` a .png's metres
    per count."""
    from gpnav.simulation.environments import ENV_PRESETS
    from gpnav.simulation.environments import task as get_task

    chosen = get_task(task) if task is not None else None
    if env is None and terrain_path is None:
        if chosen is None:
            raise InputError("give --task, --env or --terrain")
        env = chosen.env
    if env is not None:
        env = env.strip().upper()
        if env not in ENV_PRESETS:
            raise InputError(f"unknown environment {env!r} (known: {', '.join(ENV_PRESETS)})")
        if terrain_path is not None:
            raise InputError("give either --env or --terrain, not both")
        if chosen is not None and chosen.env != env and (start_xy is None or goal_xy is None):
            raise InputError(f"task {chosen.name} belongs to environment {chosen.env}, not {env}")
    explicit = start_xy is not None or goal_xy is not None
    start_xy = start_xy or (chosen.start_xy if chosen else None)
    goal_xy = goal_xy or (chosen.goal_xy if chosen else None)
    if start_xy is None or goal_xy is None:
        raise InputError("give --task, or both --start X,Y and --goal X,Y")
    preset = check_preset(preset) if preset is not None else env
    cfg = preset_config(preset, config_path, overrides)
    terrain = None
    options = {
        k: v
        for k, v in (("resolution_m", terrain_resolution_m), ("height_scale", height_scale))
        if v is not None
    }
    if terrain_path is not None:
        from gpnav.simulation.loaders import load_terrain

        terrain = load_terrain(
            terrain_path,
            resolution_m=terrain_resolution_m,
            height_scale=height_scale,
            apron_m=apron_m,
        )
    return Scenario(
        cfg=cfg,
        start_xy=start_xy,
        goal_xy=goal_xy,
        env=env,
        terrain=terrain,
        label=chosen.name if chosen is not None and not explicit else "custom",
        where=(
            env
            if env is not None
            else Path(terrain_path).stem + (f"-apron{apron_m:g}" if apron_m > 0 else "")
        )
        + (f"-preset{preset}" if preset is not None and preset != env else ""),
        terrain_path=None if terrain_path is None else Path(terrain_path),
        apron_m=apron_m if terrain_path is not None else 0.0,
        preset=preset,
        terrain_options=options or None,
    )


def check_preset(preset: str) -> str:
    """``preset`` as an environment preset's name ("A", "B"); ``InputError`` otherwise."""
    from gpnav.simulation.environments import ENV_PRESETS

    name = preset.strip().upper()
    if name not in ENV_PRESETS:
        raise InputError(f"unknown preset {preset!r} (known: {', '.join(ENV_PRESETS)})")
    return name


def preset_config(
    preset: str | None,
    config_path: str | Path | None = None,
    overrides: dict[str, Any] | None = None,
) -> GpnavConfig:
    """The configuration: environment ``preset``'s values (none for None), then the file at
    ``config_path``, then ``overrides``."""
    from gpnav.simulation.environments import ENV_PRESETS

    base = merge(GpnavConfig(), ENV_PRESETS[preset]) if preset is not None else GpnavConfig()
    return load_config(config_path, overrides, base)
