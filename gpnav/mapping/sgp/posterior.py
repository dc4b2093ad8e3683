"""The SGPR posterior in closed form (NumPy, float64) and the prediction at query points.

Built from the factors of the bound's last evaluation (``bound._collapsed_bound``), it is
cheaper than GPyTorch's prediction path and also gives the analytic gradient of the mean. With
inducing inputs U (m, 2), points X (n, 2) and queries X* (q, 2)::

    Kuu (m, m) = k(U, U) + jitter * s * I,   L = chol(Kuu)
    A   (m, n) = L^-1 k(U, X) / sigma_n,     B = I + A A^T,   LB = chol(B)
    v   (m,)   = LB^-1 A (z - m(X)) / sigma_n,  w (m,) = L^-T LB^-T v
    C   (m, m) = L^-T (I - B^-1) L^-1  (= Kuu^-1 - (Kuu + Kuf Kfu / sigma_n^2)^-1)
    mean (q,)  = m(X*) + k(X*, U) w
    var  (q,)  = k(x*, x*) - diag(k(X*, U) C k(U, X*))           (latent f, no noise)
    grad (q,2) = g + sum_j w_j dk(x*, u_j)/dx*

This is GPyTorch's SGPR predictive distribution (with its default diagonal correction); far
from every point the variance returns to the prior s, which is what the uncertainty mask needs.
Beside the mean, the same posterior about the best constant mean c0 (the GLS fit of a constant
at the same kernel values), c0 + k(X*, U) w0 with w0 from z - c0 as w is from z - m(X)
(``Prediction.level_mean``): far from the points it returns to c0, not to the plane.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from gpnav.mapping.background import background
from gpnav.mapping.sgp.hyperparameters import Hyperparameters
from gpnav.mapping.sgp.kernel import _exp, _profile, _sq_dist
from gpnav.mapping.sgp.linalg import _solve_lower

_PREDICT_ELEMENTS = 131072  # query x inducing values a block of the prediction: it stays in cache


class Prediction(NamedTuple):
    """The posterior at q points: mean (m), latent variance (m^2), mean gradient (q, 2), and the
    mean of the same posterior about the best constant mean instead of the learned plane (m:
    the two agree where the data decide, and far from every point this one returns to the
    level of the ground, the other to the plane)."""

    mean: np.ndarray
    variance: np.ndarray
    gradient: np.ndarray
    level_mean: np.ndarray


def _posterior(
    u: np.ndarray,
    lu: np.ndarray,
    lb: np.ndarray,
    c: np.ndarray,
    b_inv: np.ndarray,
    c_level: np.ndarray,
    level: float,
) -> dict[str, np.ndarray] | None:
    """The SGPR posterior (see the module docstring) from the bound's factors L = chol Kuu,
    LB = chol B, c = LB^-1 A r / sn and B^-1; None where it is not finite. Beside it, the
    weights ``w_level`` of the same posterior about the best constant mean, ``level`` (m, the
    generalised least-squares fit of a constant at the same kernel values; ``c_level`` its
    LB^-1 A r / sn). The posterior's arrays: u (m, 2), c = C (m, m), w (m,), w_level (m,),
    level (a 0-d array)."""
    both = np.column_stack([c, c_level])
    w, w_level = _solve_lower(lu, _solve_lower(lb, both, transpose=True), transpose=True).T
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(w_level)) and math.isfinite(level)):
        return None
    # var = s - diag(Ksu C Kus) with C = Kuu^-1 - L^-T B^-1 L^-1 = L^-T (I - B^-1) L^-1,
    # by two triangular solves: L^-T (L^-T X)^T for the symmetric X
    half = _solve_lower(lu, np.eye(len(u)) - b_inv, transpose=True)
    cov = _solve_lower(lu, half.T, transpose=True)
    return {"u": u, "c": 0.5 * (cov + cov.T), "w": w, "w_level": w_level, "level": np.array(level)}


def _predict(
    p: dict[str, np.ndarray], h: Hyperparameters, kernel: str, xy: np.ndarray
) -> Prediction:
    """The posterior ``p`` (``_posterior``'s) of a fit with hyperparameters ``h`` at the query
    points ``xy`` (q, 2), in blocks of queries that keep the (block, m) kernel values in cache:
    every other block on a background thread (BLAS and torch release the GIL), the second core
    being free once the fit is done; each block's arithmetic is the same on either thread."""
    s, inv_l2 = h.outputscale_m2, 1.0 / h.lengthscale_m**2
    xq = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    # sums over the inducing points as matrix-vector products: w, w times u's x and y, and
    # the weights about the constant mean
    wu = np.column_stack([p["w"], p["w"][:, None] * p["u"], p["w_level"]])
    mean_gradient = np.array([h.mean_dzdx, h.mean_dzdy])

    def block(xs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d2 = _sq_dist(xs, p["u"])
        if kernel == "se":  # g' = -g / 2
            d2 *= -0.5 * inv_l2
            g = _exp(d2)
            gwu = g @ wu
            dgwu = -0.5 * gwu[:, :3]
        else:
            d2 *= inv_l2
            g, dg = _profile(kernel, d2, h.alpha)
            gwu, dgwu = g @ wu, dg @ wu[:, :3]
        quadratic = np.einsum("qm,qm->q", g @ p["c"], g)
        return (
            h.mean_at(xs[:, 0], xs[:, 1]) + s * gwu[:, 0],
            np.maximum(s - (s * s) * quadratic, 0.0),
            # d k(x*, u_j) / d x* = s g'(d2) * 2 (x* - u_j) / l^2
            (2.0 * s * inv_l2) * (xs * dgwu[:, :1] - dgwu[:, 1:]) + mean_gradient,
            float(p["level"]) + s * gwu[:, 3],
        )

    rows = max(64, _PREDICT_ELEMENTS // len(p["u"]))  # about one block of 2500 x 100
    blocks = [xq[start : start + rows] for start in range(0, max(len(xq), 1), rows)]
    beside = [background().submit(block, xs) for xs in blocks[1::2]]
    here = [block(xs) for xs in blocks[0::2]]  # all of this thread's blocks before any wait
    done: list = [None] * len(blocks)
    done[0::2], done[1::2] = here, [f.result() for f in beside]
    return Prediction(*(np.concatenate(parts) for parts in zip(*done, strict=True)))
