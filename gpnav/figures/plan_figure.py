"""The planning figure (paper, Fig. 6): traversability map, RRT* tree, edge nodes in black,
frontier nodes in green, the chosen path. Drawn into a given ``ax``; ``write_plan_figure`` renders
with Agg and writes atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gpnav.atomic import write_with
from gpnav.figures.map_panels import PANELS
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.rrt_star import PlanResult


def draw_plan(ax, local_map: LocalMap, result: PlanResult, goal_xy=None) -> None:
    """Draw ``result`` over the traversability of ``local_map`` into ``ax`` (map frame, m).

    ``goal_xy``: the goal in the map frame, drawn when it lies in view."""
    from matplotlib.collections import LineCollection

    g = local_map.geometry
    image = ax.imshow(
        local_map["traversability"],
        origin="lower",
        extent=g.extent_m,
        cmap=PANELS["traversability"][2],  # purple = safe, red = unsafe, as in map panels
        vmin=0.0,
        vmax=1.0,
        interpolation="nearest",
    )
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="traversability τ")
    has_parent = result.parents >= 0
    if has_parent.any():
        child = result.nodes[has_parent, :2]
        parent = result.nodes[result.parents[has_parent], :2]
        ax.add_collection(
            LineCollection(
                np.stack([parent, child], axis=1),
                colors="white",
                linewidths=0.4,
                alpha=0.6,
                label="tree",
            )
        )
    if len(result.edge_nodes):
        ax.scatter(*result.edge_nodes[:, :2].T, s=9, c="black", label="edge nodes")
    if len(result.frontier_nodes):
        ax.scatter(*result.frontier_nodes[:, :2].T, s=9, c="lime", label="frontier nodes")
    if len(result.waypoints):
        ax.plot(*result.waypoints[:, :2].T, color="red", linewidth=2.0, label="path")
    markers = [
        (result.subgoal, dict(s=80, marker="*", c="orange", edgecolors="black", label="sub-goal")),
        (
            result.nodes[0] if result.nodes.size else None,
            dict(s=50, marker="o", c="red", edgecolors="white", label="robot"),
        ),
    ]
    for point, style in markers:
        if point is not None:
            ax.scatter(*point[:2], zorder=5, **style)
    xmin, xmax, ymin, ymax = g.extent_m
    if goal_xy is not None and xmin <= goal_xy[0] <= xmax and ymin <= goal_xy[1] <= ymax:
        ax.scatter(*goal_xy, s=90, marker="X", c="red", edgecolors="white", zorder=5, label="goal")
    ax.set_xlim(xmin, xmax)
    ax.set_ylim(ymin, ymax)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, map frame)")
    ax.set_ylabel("y (m, map frame)")
    ax.set_title(f"RRT*: {result.status}, {result.tree_size} nodes")
    ax.legend(loc="upper right", fontsize=6, framealpha=0.7)


def write_plan_figure(
    path: str | Path, local_map: LocalMap, result: PlanResult, goal_xy=None
) -> None:
    """Render ``draw_plan`` to a PNG at ``path`` (Agg, atomic)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 5.0), dpi=120)
    FigureCanvasAgg(fig)
    draw_plan(fig.add_subplot(1, 1, 1), local_map, result, goal_xy)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, format="png"))
