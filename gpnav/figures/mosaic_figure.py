"""The mosaic's panels (matplotlib, Agg): fused elevation, uncertainty, traversability and the
number of frames fused per cell, in the world frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from gpnav.atomic import write_with
from gpnav.figures.map_panels import draw_grid
from gpnav.mapping.mosaic import Mosaic

PANELS = (
    ("elevation", "Elevation (world z)", "m", "viridis", None),
    ("sigma", "Uncertainty $\\sigma$", "m", "gray", None),
    ("traversability", "Traversability $\\tau$", "0 safe - 1 unsafe", "rainbow", (0.0, 1.0)),
    ("count", "Frames fused", "frames", "cividis", None),
)


def draw_mosaic_layer(ax: Axes, mosaic: Mosaic, name: str) -> None:
    """Draw one panel of ``PANELS`` into ``ax`` with its colour bar; unseen cells blank."""
    _, title, unit, cmap, limits = next(p for p in PANELS if p[0] == name)
    if name == "sigma":
        values = mosaic.sigma
    elif name == "count":
        values = np.where(mosaic.count > 0, mosaic.count, np.nan)
    else:
        values = np.asarray(mosaic[name], dtype=np.float64)
    draw_grid(ax, values, mosaic.geometry, title, unit, cmap, limits)


def write_mosaic_figure(path: str | Path, mosaic: Mosaic) -> Path:
    """Write the 2 x 2 panel of ``mosaic`` as a PNG at ``path`` (atomically)."""
    figure = Figure(figsize=(10.0, 8.4), layout="constrained")
    for ax, panel in zip(figure.subplots(2, 2).ravel(), PANELS, strict=True):
        draw_mosaic_layer(ax, mosaic, panel[0])
    figure.suptitle(f"mosaic of {len(mosaic.frames)} frames", fontsize=10)
    write_with(path, lambda tmp: figure.savefig(tmp, format="png", dpi=90))
    return Path(path)
