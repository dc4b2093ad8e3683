"""Terrains: a heightfield raster on a grid geometry, with its ground-truth height function.

Generated terrains keep their analytic function; loaded ones (DEMs, meshes) use bilinear
interpolation of the raster, which is also what the physics heightfield represents.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpnav.grid import GridGeometry

HeightFn = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass
class Terrain:
    """Heights (H x W, m; row = y, column = x) on ``geometry``; ``height_fn`` when analytic;
    ``source``: what a loaded terrain was read from (kind, units, cell size, offset)."""

    heights: np.ndarray
    geometry: GridGeometry
    name: str = "terrain"
    height_fn: HeightFn | None = None
    source: dict[str, Any] = field(default_factory=dict)

    @classmethod
    def from_function(cls, fn: HeightFn, geometry: GridGeometry, name: str = "terrain") -> Terrain:
        xs, ys = geometry.cell_centres()
        return cls(np.asarray(fn(xs, ys), dtype=np.float64), geometry, name, fn)

    @property
    def bounds_xy(self) -> tuple[float, float, float, float]:
        """(xmin, xmax, ymin, ymax) of the cell centres, m."""
        g = self.geometry
        x0, y0 = g.origin_xy
        return (x0, x0 + (g.width - 1) * g.resolution_m, y0, y0 + (g.height - 1) * g.resolution_m)

    def with_apron(self, apron_m: float) -> Terrain:
        """A raster copy of this terrain extended by ``apron_m`` on every side with its border
        heights, as a simulator's ground plane around a model would be (no analytic function)."""
        if apron_m <= 0:
            return self
        g = self.geometry
        pad = int(np.ceil(apron_m / g.resolution_m))
        heights = np.pad(self.heights, pad, mode="edge")
        origin = (g.origin_xy[0] - pad * g.resolution_m, g.origin_xy[1] - pad * g.resolution_m)
        geometry = GridGeometry(heights.shape, origin, g.resolution_m)
        return Terrain(heights, geometry, self.name, source=self.source)

    def inside(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        xmin, xmax, ymin, ymax = self.bounds_xy
        return (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Ground-truth height at (x, y), m (edge values continue outside the raster)."""
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        if self.height_fn is not None:
            return np.asarray(self.height_fn(x, y), dtype=np.float64)
        return self.bilinear(x, y)

    def bilinear(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Bilinear interpolation of the raster (clamped at its border)."""
        g = self.geometry
        h, w = g.shape
        fc = np.clip((np.asarray(x, float) - g.origin_xy[0]) / g.resolution_m, 0, w - 1)
        fr = np.clip((np.asarray(y, float) - g.origin_xy[1]) / g.resolution_m, 0, h - 1)
        c0 = np.minimum(np.floor(fc).astype(np.int64), w - 2)
        r0 = np.minimum(np.floor(fr).astype(np.int64), h - 2)
        tc = fc - c0
        tr = fr - r0
        z = self.heights
        top = z[r0, c0] * (1 - tc) + z[r0, c0 + 1] * tc
        bottom = z[r0 + 1, c0] * (1 - tc) + z[r0 + 1, c0 + 1] * tc
        return top * (1 - tr) + bottom * tr

    def gradient(self, x: np.ndarray, y: np.ndarray, eps_m: float = 0.01) -> np.ndarray:
        """(dz/dx, dz/dy) at (x, y) by central differences, shape (..., 2)."""
        x = np.asarray(x, float)
        y = np.asarray(y, float)
        gx = (self.height(x + eps_m, y) - self.height(x - eps_m, y)) / (2 * eps_m)
        gy = (self.height(x, y + eps_m) - self.height(x, y - eps_m)) / (2 * eps_m)
        return np.stack([gx, gy], axis=-1)

    def slope_rad(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True slope angle atan(|grad z|) at (x, y)."""
        return np.arctan(np.linalg.norm(self.gradient(x, y), axis=-1))


def describe_source(source: dict[str, Any]) -> str:
    """One line on what a loaded terrain was read as: kind, surface, units, cell, offset."""
    if not source:
        return "generated"
    parts = [str(source.get("kind", "?"))]
    if source.get("surface"):
        parts.append(str(source["surface"]))
    units = source.get("units") or {}
    if units:
        unit = units.get("horizontal", "?")
        if units.get("vertical") not in (None, unit):
            unit += f", heights in {units['vertical']}"
        crs = f", {units['crs']}" if units.get("crs") else ""
        parts.append(f"units {unit} ({units.get('source', '?')}{crs})")
    parts.append(f"{source.get('cell_size_m', 0):g} m cells")
    offset = source.get("offset_m") or [0.0, 0.0]
    if any(offset):
        text = f"centred: file x, y = terrain x, y + ({offset[0]:.0f}, {offset[1]:.0f}) m"
        per_unit = units.get("horizontal_m", 1.0)
        if per_unit != 1.0:
            text += f", divided by {per_unit:.10g} m a {units.get('horizontal')}"
        parts.append(text)
    return "; ".join(parts)
