"""The stationary kernels on squared distances: k(x, x') = s g(d2), d2 = |x - x'|^2 / l^2.

The unit-scale profiles g of d2 and their derivatives, with r = sqrt(3 d2) (Matern 3/2) or
sqrt(5 d2) (Matern 5/2) and b = 1 + d2 / (2 alpha) (RQ)::

    se        g = exp(-d2 / 2)                 dg/d(d2) = -g / 2
    matern32  g = (1 + r) exp(-r)              dg/d(d2) = -3/2 exp(-r)
    matern52  g = (1 + r + r^2 / 3) exp(-r)    dg/d(d2) = -5/6 (1 + r) exp(-r)
    rq        g = b^-alpha                     dg/d(d2) = -1/2 b^(-alpha - 1)
                                               dg/d(alpha) = g (d2 / (2 alpha b) - log b)

The same functions serve the bound (its gradient over l through d2 dg/d(d2), over alpha through
dg/d(alpha)) and the prediction (the mean's gradient through dg/d(d2)). Arrays are float64, of
any shape: d2 (p, q) for p points against q.
"""

from __future__ import annotations

import numpy as np
import torch

from gpnav.errors import ConfigError

KERNELS = ("se", "matern32", "matern52", "rq")


def _exp(x: np.ndarray) -> np.ndarray:
    """exp(x), elementwise, by torch (faster than NumPy's here) on a view of the same memory:
    the result keeps x's layout."""
    return torch.from_numpy(x).exp().numpy()


def _profile(kernel: str, d2: np.ndarray, alpha: float | None) -> tuple[np.ndarray, np.ndarray]:
    """Unit-scale kernel g(d2) and dg/d(d2) of the scaled squared distance d2 = |x - x'|^2 / l^2."""
    if kernel == "se":
        g = _exp(-0.5 * d2)
        return g, -0.5 * g
    if kernel == "matern32":
        r = np.sqrt(3.0 * d2)
        e = _exp(-r)
        return (1.0 + r) * e, -1.5 * e
    if kernel == "matern52":
        r = np.sqrt(5.0 * d2)
        e = _exp(-r)
        return (1.0 + r + r * r / 3.0) * e, -(5.0 / 6.0) * (1.0 + r) * e
    if kernel == "rq":
        base = 1.0 + d2 / (2.0 * alpha)
        return base ** (-alpha), -0.5 * base ** (-alpha - 1.0)
    raise ConfigError(f"sgp.kernel: unknown kernel {kernel!r} (known: {', '.join(KERNELS)})")


def _sq_dist(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Squared distances (p, q) between rows of a (p, 2) and b (q, 2), never negative."""
    d2 = a @ (-2.0 * b.T)
    d2 += (a * a).sum(1)[:, None]
    d2 += (b * b).sum(1)[None, :]
    return np.maximum(d2, 0.0, out=d2)


def _alpha_derivative(d2: np.ndarray, g: np.ndarray, alpha: float) -> np.ndarray:
    """dg/d(alpha) of the unit RQ kernel g = (1 + d2 / (2 alpha))^-alpha."""
    base = 1.0 + d2 / (2.0 * alpha)
    return g * (d2 / (2.0 * alpha * base) - np.log(base))


def _profile_terms(
    kernel: str, sq_dist: np.ndarray, lengthscale: float, alpha: float | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Unit-scale kernel g(d2) of d2 = sq_dist / l^2, d2 * dg/d(d2) (the length-scale
    derivative's factor) and d2 itself where the kernel's alpha derivative needs it (RQ), in as
    few elementwise passes and new buffers as the kernel allows: they dominate small fits."""
    if kernel == "se":
        half = sq_dist * (-0.5 / lengthscale**2)
        g = _exp(half)
        return g, np.multiply(half, g, out=half), None
    d2 = sq_dist / lengthscale**2
    g, dg = _profile(kernel, d2, alpha)
    return g, np.multiply(dg, d2, out=dg), d2 if kernel == "rq" else None
