"""Synthetic local maps and independent reference checks for the planner tests."""

from __future__ import annotations

import numpy as np

from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LAYERS, LocalMap


def make_map(tau: np.ndarray, resolution_m: float = 0.2, pose=None) -> LocalMap:
    """A map centred on the robot with the given traversability and flat ground."""
    h, w = tau.shape
    geometry = GridGeometry.centred(w * resolution_m, h * resolution_m, resolution_m)
    layers = {k: np.zeros(tau.shape, np.float32) for k in LAYERS}
    layers["traversability"] = np.asarray(tau, np.float32)
    return LocalMap(geometry, layers, pose=None if pose is None else np.asarray(pose, float))


def footprint_blocked(local_map: LocalMap, xy: np.ndarray, tau_crit: float, k: int) -> np.ndarray:
    """Independent reference: blocked cells in the k x k window around each point (N, 2)."""
    tau = local_map["traversability"]
    rc = local_map.geometry.world_to_cell(np.asarray(xy, float))
    lo = k // 2
    out = []
    for r, c in rc:
        window = tau[max(r - lo, 0) : max(r - lo + k, 0), max(c - lo, 0) : max(c - lo + k, 0)]
        out.append(int((window > tau_crit).sum()))
    return np.array(out)


def resample(waypoints: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points along the polyline every ``spacing_m`` or closer (N, 2)."""
    pts = [waypoints[:1, :2]]
    for a, b in zip(waypoints[:-1, :2], waypoints[1:, :2], strict=True):
        k = max(int(np.ceil(np.hypot(*(b - a)) / spacing_m)), 1)
        pts.append(a + (b - a) * np.linspace(0, 1, k + 1)[1:, None])
    return np.concatenate(pts)
