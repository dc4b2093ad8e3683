"""The Fig. 3 style figure of one map frame: (a) the terrain around the robot, (b) elevation,
(c) slope, (d) uncertainty, (e) flatness, (f) step height, (g) traversability with the uncertainty
mask, (h) traversability with the RRT* tree and path.

Panels (b)-(g) are ``gpnav.figures.map_panels``' layer panels and (h) is
``gpnav.figures.plan_figure.draw_plan``. The plan of (h) is recomputed with the planner, seeded,
so the tree can be drawn: with the goal and seed of a ``gpnav plan`` run made on the same frame
when one is given, else towards a goal ``DEFAULT_GOAL_AHEAD_M`` ahead of the robot (outside the
map, so the sub-goal selection shows). Panel (a) is the ground truth under the map when the
terrain and the frame's pose are known, else a hill-shaded rendering of the elevation map.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gpnav.config import GpnavConfig, from_dict
from gpnav.errors import GpnavError
from gpnav.grid import world_to_map_xy
from gpnav.mapping.local_map import LocalMap
from gpnav.reporting import figures as F
from gpnav.reporting.runs import MapRun, PlanRun, RunSet
from gpnav.runs.folder import RunFolder
from gpnav.simulation.terrain import Terrain

if TYPE_CHECKING:
    from gpnav.reporting.builder import ReportBuilder

DEFAULT_GOAL_AHEAD_M = 10.0

# panel letter and map_panels' layer name, in the paper's order
LAYER_PANELS = (
    ("b", "elevation"),
    ("c", "slope"),
    ("d", "sigma"),
    ("e", "flatness"),
    ("f", "step_height"),
    ("g", "traversability"),
)
MASK_COLOUR = (0.6, 0.6, 0.6, 1.0)  # masked cells: plain grey, as 'uncertain'


def pick_frame(run: MapRun, frame: int | None) -> Path | None:
    """The file of frame ``frame`` (its index in the input), or the last frame; None if absent."""
    if not run.frame_paths:
        return None
    if frame is None:
        return run.frame_paths[-1]
    wanted = RunFolder(run.path).frames.path(frame)
    return wanted if wanted in run.frame_paths else None


def recorded_config(config: dict[str, Any], what: str) -> tuple[GpnavConfig, str | None]:
    """The configuration a frame or plan recorded, or the defaults and a note why."""
    if not config:
        return GpnavConfig(), f"the {what} records no configuration; planner defaults used"
    try:
        return from_dict(GpnavConfig, config), None
    except GpnavError as exc:
        return GpnavConfig(), f"{what} configuration unusable ({exc}); planner defaults used"


def _matching_plan(plans: list[PlanRun], frame_path: Path) -> PlanRun | None:
    """A plan run made on this frame file (plan.json's ``source`` names the map file)."""
    for p in plans:
        src = p.plan.get("source")
        if isinstance(src, str) and src and Path(src).resolve() == frame_path.resolve():
            return p
    return None


def _plan_goal(plan: PlanRun, local_map: LocalMap) -> tuple[float, float] | None:
    """The plan run's goal in the map frame (plan.json's ``goal`` is in its ``frame``: world
    when the map had a pose, else map)."""
    goal = plan.plan.get("goal")
    if not isinstance(goal, list | tuple) or len(goal) < 2:
        return None
    xy = np.asarray(goal[:2], dtype=float)
    if plan.plan.get("frame") == "world":
        if local_map.pose is None:
            return None
        xy = world_to_map_xy(xy, np.asarray(local_map.pose, dtype=float))
    return float(xy[0]), float(xy[1])


def draw_uncertainty_mask(ax: Any, local_map: LocalMap, sigma_crit_m: float) -> None:
    """Grey over the cells the uncertainty mask sets untraversable (sigma > sigma_crit_m), so
    panel (g) tells masked cells from cells that are steep or rough."""
    masked = local_map.sigma > sigma_crit_m
    rgba = np.zeros((*masked.shape, 4))
    rgba[masked] = MASK_COLOUR
    ax.imshow(rgba, origin="lower", extent=local_map.geometry.extent_m, interpolation="nearest")


def draw_frame_figure(
    fig: Any,
    local_map: LocalMap,
    plan: Any,
    goal_xy_map: tuple[float, float],
    terrain: Terrain | None,
    sigma_crit_m: float,
) -> None:
    """Lay the eight panels out on ``fig`` (2 x 4)."""
    from gpnav.figures.map_panels import PANELS, draw_layer
    from gpnav.figures.plan_figure import draw_plan

    axes = fig.subplots(2, 4).ravel()
    if terrain is not None and local_map.pose is not None:
        F.draw_terrain_window(axes[0], terrain, local_map.pose, local_map.geometry)
    else:
        F.draw_elevation_surface(axes[0], local_map["elevation"], local_map.geometry)
    for ax, (letter, name) in zip(axes[1:7], LAYER_PANELS, strict=True):
        draw_layer(ax, local_map, name)
        ax.set_title(f"({letter}) {PANELS[name][0]}", fontsize=9)
    draw_uncertainty_mask(axes[6], local_map, sigma_crit_m)
    axes[6].set_title(f"(g) {PANELS['traversability'][0]}, mask in grey", fontsize=9)
    draw_plan(axes[7], local_map, plan, goal_xy_map)
    axes[7].set_title(f"(h) RRT* on $M_\\tau$: {plan.status}", fontsize=9)


def frame_section(
    b: ReportBuilder, runs: RunSet, frame: int | None, terrain: Terrain | None
) -> None:
    """Add the Fig. 3 style figure of the chosen frame of every map run to the report."""
    from gpnav.planning.rrt_star import plan_path

    sec = b.section("Fig. 3 style: traversability analysis of one map frame")
    if not runs.maps:
        sec.notes.append("no map run given")
        return
    for run in runs.maps:
        path = pick_frame(run, frame)
        if path is None:
            what = "no frames" if not run.frame_paths else f"no frame {frame}"
            sec.notes.append(f"{run.path.name}: {what}")
            continue
        local_map = LocalMap.load(path)
        match = _matching_plan(runs.plans, path)
        if match:  # the plan run's own planner and robot settings, so its plan is reproduced
            cfg, note = recorded_config(match.plan.get("config") or {}, "plan")
        else:
            cfg, note = recorded_config(local_map.config, "frame")
        if note:
            sec.notes.append(f"{run.path.name}: {note}")
        goal = _plan_goal(match, local_map) if match else None
        seed = int(match.plan.get("seed", cfg.planner.seed)) if match else cfg.planner.seed
        if goal is None:
            goal = (DEFAULT_GOAL_AHEAD_M, 0.0)
        plan = plan_path(local_map, goal, cfg.planner, cfg.robot, seed=seed)
        if terrain is None or local_map.pose is None:
            sec.notes.append(
                f"{run.path.name}: panel (a) shows the hill-shaded elevation map "
                "(no ground-truth terrain; pass --terrain, and the frame needs a pose)"
            )
        fig = b.new_figure(17.0, 7.8)
        draw_frame_figure(fig, local_map, plan, goal, terrain, cfg.robot.sigma_crit_m)
        fig.suptitle(f"{run.path.name}, {path.name}")
        source = (
            f"the goal and seed of {match.path.name}"
            if match
            else (f"a goal {DEFAULT_GOAL_AHEAD_M:g} m ahead of the robot, seed {seed}")
        )
        b.add_figure(
            sec,
            fig,
            f"fig3_{run.path.name}_{path.stem}",
            f"Map frame {local_map.frame_index} of {run.path.name}",
            "Traversability analysis of one observation (map frame: x ahead, y left, robot at "
            "the origin): ground truth or hill shading, elevation, slope, uncertainty, flatness, "
            "step height, traversability with the uncertainty mask, and the RRT* tree, edge "
            f"(black) and frontier (green) nodes and path, planned with {source}.",
        )
