"""A terrain at a glance (``gpnav info TERRAIN``): its heights, shaded, the ground the robot may
not stand on in red, and the oracle's path from start to goal. Agg, written atomically."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gpnav.atomic import write_with
from gpnav.evaluation.terrain_look import TerrainLook
from gpnav.simulation.terrain import Terrain


def draw_terrain(ax, terrain: Terrain, look: TerrainLook) -> None:
    """Draw ``terrain`` with ``look``'s unsafe cells, start, goal and path into ``ax`` (m)."""
    from matplotlib.colors import LightSource, ListedColormap

    g = terrain.geometry
    xmin, xmax, ymin, ymax = terrain.bounds_xy
    half = g.resolution_m / 2
    extent = (xmin - half, xmax + half, ymin - half, ymax + half)
    shade = LightSource(azdeg=315, altdeg=45).hillshade(
        terrain.heights, dx=g.resolution_m, dy=g.resolution_m
    )
    image = ax.imshow(terrain.heights, origin="lower", extent=extent, cmap="terrain")
    ax.imshow(shade, origin="lower", extent=extent, cmap="gray", alpha=0.35)
    ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04, label="height (m)")
    s = look.safety
    sx0, sy0 = s.geometry.origin_xy
    sh = s.geometry.resolution_m / 2
    s_extent = (
        sx0 - sh,
        sx0 + (s.geometry.width - 1) * s.geometry.resolution_m + sh,
        sy0 - sh,
        sy0 + (s.geometry.height - 1) * s.geometry.resolution_m + sh,
    )
    unsafe = np.where(s.safe, np.nan, 1.0)
    red = ListedColormap(["red"])
    ax.imshow(unsafe, origin="lower", extent=s_extent, cmap=red, alpha=0.35, vmin=0, vmax=1)
    facts = look.facts
    if look.path is not None:
        ax.plot(*look.path.path_xy.T, color="white", linewidth=2.4)
        ax.plot(*look.path.path_xy.T, color="black", linewidth=1.2, label="oracle path")
    for key, marker in (("start", "o"), ("goal", "X")):
        if key in facts:
            ax.scatter(
                *facts[key]["xy"],
                s=70,
                marker=marker,
                c="yellow",
                edgecolors="black",
                zorder=5,
                label=f"{key} ({facts[key]['ground']})",
            )
    length = facts.get("oracle_length_m")
    title = f"{terrain.name}: unsafe ground red ({1 - facts['safe_share']:.0%})"
    if "start" in facts:
        title += f"; oracle {length:.1f} m" if length is not None else "; no safe path"
    ax.set_title(title, fontsize=9)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, terrain frame)")
    ax.set_ylabel("y (m, terrain frame)")
    if "start" in facts:
        ax.legend(loc="upper right", fontsize=6, framealpha=0.7)


def write_terrain_figure(path: str | Path, terrain: Terrain, look: TerrainLook) -> None:
    """Render ``draw_terrain`` to a PNG at ``path`` (Agg, atomic)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    xmin, xmax, ymin, ymax = terrain.bounds_xy
    aspect = (ymax - ymin) / max(xmax - xmin, 1e-9)
    fig = Figure(figsize=(7.0, float(np.clip(7.0 * aspect, 3.0, 9.0)) + 0.6), dpi=120)
    FigureCanvasAgg(fig)
    draw_terrain(fig.add_subplot(1, 1, 1), terrain, look)
    fig.tight_layout()
    write_with(path, lambda tmp: fig.savefig(tmp, format="png"))
