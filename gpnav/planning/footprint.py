"""Footprint-based assessment of the planner (paper, Methodology C), precomputed per map.

For a footprint window m_delta of k x k cells centred on a cell, the paper counts

    n_coll = sum_ij 1(m_delta[i, j] > tau_crit).

``FootprintGrid`` computes n_coll for every cell at once as a box sum of the blocked mask (an
integral image, cells outside the map count as free), and a ``crosses_border`` mask of the cells
whose window leaves the map. A segment check is then: resample at no more than the map resolution,
look the samples up, done. Both images carry one extra row and column (copies of the last ones) so
that a point exactly on the far edge of the map never indexes out of range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from gpnav.grid import GridGeometry


def blocked_count_image(blocked: np.ndarray, window_cells: int) -> np.ndarray:
    """n_coll of a ``window_cells`` x ``window_cells`` footprint centred on every cell (H x W int).

    The window covers rows ``r - k // 2 .. r - k // 2 + k - 1`` (likewise columns); cells outside
    the map contribute nothing.
    """
    k = int(window_cells)
    h, w = blocked.shape
    lo = k // 2
    padded = np.zeros((h + k, w + k), dtype=np.int64)
    padded[lo + 1 : lo + 1 + h, lo + 1 : lo + 1 + w] = blocked
    integral = padded.cumsum(0).cumsum(1)
    # the window of cell (r, c) is padded rows r + 1 .. r + k, columns c + 1 .. c + k
    r0, c0 = np.arange(h)[:, None], np.arange(w)[None, :]
    r1, c1 = r0 + k, c0 + k
    return integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]


def border_crossing_mask(shape: tuple[int, int], window_cells: int) -> np.ndarray:
    """True for the cells whose k x k footprint window leaves the map (H x W bool)."""
    h, w = shape
    k = int(window_cells)
    lo = k // 2
    hi = k - 1 - lo
    rows = np.arange(h)
    cols = np.arange(w)
    row_out = (rows < lo) | (rows > h - 1 - hi)
    col_out = (cols < lo) | (cols > w - 1 - hi)
    return row_out[:, None] | col_out[None, :]


def _pad_edge(image: np.ndarray) -> np.ndarray:
    return np.pad(image, ((0, 1), (0, 1)), mode="edge")


@dataclass
class FootprintGrid:
    """Per-map lookup tables of the footprint check, flattened on a (H + 1) x (W + 1) grid.

    ``counts``: n_coll per cell; ``border``: footprint leaves the map; ``elevation`` (m, NaN
    filled with the median) and ``traversability`` (NaN counts as 1) for cost and lifting to 3D.
    """

    geometry: GridGeometry
    window_cells: int
    tau_crit: float
    counts: np.ndarray  # flat int64
    border: np.ndarray  # flat bool
    elevation: np.ndarray  # flat float64
    traversability: np.ndarray  # flat float64
    stride: int  # W + 1

    @classmethod
    def build(
        cls,
        geometry: GridGeometry,
        traversability: np.ndarray,
        elevation: np.ndarray,
        tau_crit: float,
        window_cells: int,
        free_xy: tuple[float, float] | None = None,
    ) -> FootprintGrid:
        """Precompute the tables. ``free_xy``: a point (the robot) whose own window is counted as
        free, since the robot stands there."""
        tau = np.asarray(traversability, dtype=np.float64)
        tau = np.where(np.isfinite(tau), tau, 1.0)
        blocked = tau > tau_crit
        if free_xy is not None:
            r, c = (int(v) for v in geometry.world_to_cell(np.asarray(free_xy, dtype=float)))
            lo = window_cells // 2
            rs, cs = max(r - lo, 0), max(c - lo, 0)
            blocked[rs : max(r - lo + window_cells, 0), cs : max(c - lo + window_cells, 0)] = False
        elev = np.asarray(elevation, dtype=np.float64)
        finite = np.isfinite(elev)
        fill = float(np.median(elev[finite])) if finite.any() else 0.0
        elev = np.where(finite, elev, fill)
        counts = blocked_count_image(blocked, window_cells)
        border = border_crossing_mask(geometry.shape, window_cells)
        return cls(
            geometry=geometry,
            window_cells=int(window_cells),
            tau_crit=float(tau_crit),
            counts=_pad_edge(counts).ravel(),
            border=_pad_edge(border).ravel(),
            elevation=_pad_edge(elev).ravel(),
            traversability=_pad_edge(tau).ravel(),
            stride=geometry.width + 1,
        )

    def flat_index(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Flat index of the cells holding points (x, y) that lie inside the map's extent."""
        g = self.geometry
        inv = 1.0 / g.resolution_m
        col = ((x - g.origin_xy[0]) * inv + 0.5).astype(np.int64)
        row = ((y - g.origin_xy[1]) * inv + 0.5).astype(np.int64)
        np.clip(col, 0, g.width, out=col)
        np.clip(row, 0, g.height, out=row)
        return row * self.stride + col

    def free_mask(self) -> np.ndarray:
        """H x W: cells whose footprint holds no blocked cell (n_coll = 0)."""
        h, w = self.geometry.shape
        return self.counts.reshape(h + 1, w + 1)[:h, :w] == 0
