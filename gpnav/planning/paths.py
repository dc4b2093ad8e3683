"""Polyline helpers shared by every planner: resampling and line-of-sight shortcutting."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

Visible = Callable[[np.ndarray, np.ndarray], np.ndarray]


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
