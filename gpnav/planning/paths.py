"""Polyline helpers shared by every planner: sampling, resampling, line-of-sight shortcutting."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

Visible = Callable[[np.ndarray, np.ndarray], np.ndarray]


def segment_points(a: np.ndarray, b: np.ndarray, spacing_m: float) -> np.ndarray:
    """Points every ``spacing_m`` or closer (both ends included) on each segment a[i] -> b[i]
    (N, 2): (N, S, 2), one count S for all, set by the longest segment."""
    length = np.linalg.norm(b - a, axis=-1)
    s = max(2, int(math.ceil(length.max(initial=0.0) / spacing_m)) + 1)
    t = np.linspace(0.0, 1.0, s)
    return a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]


def densify(path: np.ndarray, step_m: float) -> np.ndarray:
    """Resample a polyline (K, D) so that no piece is longer than ``step_m``; keeps its vertices."""
    pieces = [path[:1]]
    for a, b in zip(path[:-1], path[1:], strict=True):
        k = max(int(math.ceil(np.hypot(*(b - a)[:2]) / step_m)), 1)
        pieces.append(a + (b - a) * np.arange(1, k + 1)[:, None] / k)
    return np.concatenate(pieces)


def shortcut(path: np.ndarray, visible: Visible) -> np.ndarray:
    """Greedy line-of-sight shortcut: from each kept vertex jump to the farthest later one in
    sight. ``visible(a, bs)`` says, for each row of ``bs``, whether segment a -> b is free."""
    keep = [0]
    i = 0
    while i < len(path) - 1:
        ok = np.asarray(visible(path[i], path[i + 1 :]))
        i = i + 1 + int(np.flatnonzero(ok)[-1]) if ok.any() else i + 1
        keep.append(i)
    return path[keep]
