"""Per-frame local-map panels in the style of the paper's Fig. 3 (matplotlib, Agg).

``draw_layer(ax, local_map, name)`` draws one layer into a given axes with its colour bar;
``map_panel_figure(local_map)`` composes elevation, uncertainty, slope, flatness, step height and
traversability. Traversability runs purple (safe) to red (unsafe); uncertainty is grey with white
= uncertain.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LocalMap

# name -> (title, colour-bar label, colormap, fixed range or None)
PANELS: dict[str, tuple[str, str, str, tuple[float, float] | None]] = {
    "elevation": ("Elevation $M_h$", "m", "viridis", None),
    "sigma": ("Uncertainty $M_\\sigma$", "m", "gray", None),
    "slope": ("Slope $M_\\Delta$", "deg", "magma", None),
    "flatness": ("Flatness $M_f$", "deg", "magma", None),
    "step_height": ("Step height $M_\\zeta$", "m", "magma", None),
    "traversability": ("Traversability $M_\\tau$", "0 safe - 1 unsafe", "rainbow", (0.0, 1.0)),
}


def layer_values(local_map: LocalMap, name: str) -> np.ndarray:
    """The array shown for panel ``name`` (angles in degrees; ``sigma`` = sqrt(variance))."""
    if name == "sigma":
        return local_map.sigma
    values = np.asarray(local_map[name], dtype=np.float64)
    return np.degrees(values) if name in ("slope", "flatness") else values


def draw_grid(
    ax: Axes,
    values: np.ndarray,
    geometry: GridGeometry,
    title: str,
    unit: str,
    cmap: str,
    limits: tuple[float, float] | None = None,
) -> None:
    """Draw one H x W layer on its geometry into ``ax`` (row = y up) with a colour bar."""
    vmin, vmax = limits if limits is not None else (None, None)
    image = ax.imshow(
        values,
        origin="lower",
        extent=geometry.extent_m,
        cmap=cmap,
        vmin=vmin,
        vmax=vmax,
        interpolation="nearest",
    )
    ax.set_title(title, fontsize=9)
    ax.set_xlabel("x (m)", fontsize=8)
    ax.set_ylabel("y (m)", fontsize=8)
    ax.tick_params(labelsize=7)
    bar = ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.04)
    bar.set_label(unit, fontsize=8)
    bar.ax.tick_params(labelsize=7)


def draw_layer(ax: Axes, local_map: LocalMap, name: str) -> None:
    """Draw layer ``name`` (a key of ``PANELS``) of ``local_map`` into ``ax`` with a colour bar."""
    title, unit, cmap, limits = PANELS[name]
    draw_grid(ax, layer_values(local_map, name), local_map.geometry, title, unit, cmap, limits)
    ax.plot([0.0], [0.0], marker="^", color="white", markeredgecolor="black", markersize=7)


def map_panel_figure(local_map: LocalMap) -> Figure:
    """A 2 x 3 panel of every layer of one frame (not attached to pyplot)."""
    figure = Figure(figsize=(12.0, 7.2), layout="constrained")
    axes = figure.subplots(2, 3)
    for ax, name in zip(axes.ravel(), PANELS, strict=True):
        draw_layer(ax, local_map, name)
    figure.suptitle(f"frame {local_map.frame_index}", fontsize=10)
    return figure
