"""The inducing inputs U (m, 2) of a fit, chosen from its points X (n, 2) by farthest-point
sampling: u_1 a random point, then u_(i+1) = argmax_x min_(j <= i) |x - u_j|^2 over X, in
O(n m)."""

from __future__ import annotations

import numpy as np


def farthest_point_indices(xy: np.ndarray, count: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of up to ``count`` points of ``xy`` (n, 2) spread by farthest-point sampling.

    Starts from a random point (``rng``); stops early when every remaining point duplicates a
    chosen one, so the inducing inputs are always distinct.
    """
    n = len(xy)
    chosen = np.empty(min(count, n), dtype=np.int64)
    chosen[0] = rng.integers(n)
    x, y = np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1])
    dx, dy = x - x[chosen[0]], y - y[chosen[0]]
    dist2 = dx * dx + dy * dy
    for i in range(1, len(chosen)):
        j = int(np.argmax(dist2))
        if dist2[j] <= 0.0:
            return chosen[:i]
        chosen[i] = j
        # in place: the loop runs once per inducing point, and new arrays cost more than the math
        np.subtract(x, x[j], out=dx)
        np.subtract(y, y[j], out=dy)
        np.multiply(dx, dx, out=dx)
        np.multiply(dy, dy, out=dy)
        np.minimum(dist2, np.add(dx, dy, out=dx), out=dist2)
    return chosen
