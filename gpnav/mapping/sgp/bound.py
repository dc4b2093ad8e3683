"""Titsias' collapsed SGPR bound and its gradient over the kernel values, in closed form.

For heights y (n,) at points X (n, 2), inducing inputs U (m, 2), the mean's design matrix
H (n, k) (k = 1: a constant; k = 3: 1, x, y for the plane) and its coefficients b (k,)::

    F = log N(y | H b, Qff + sn^2 I) - tr(Kff - Qff) / (2 sn^2),  Qff = Kfu Kuu^-1 Kuf

in O(n m^2) through L = chol Kuu (m, m), A = L^-1 Kuf / sn (m, n), B = I + A A^T = LB LB^T
and c = LB^-1 A r / sn (m,) for the residual r = y - H b::

    log|Qff + sn^2 I| = n log sn^2 + 2 sum log diag LB
    r^T (Qff + sn^2 I)^-1 r = (r.r - c.c) / sn^2,   tr Qff = sn^2 sum A^2

The mean is profiled out exactly: for given kernel values its optimum is the generalised
least-squares fit, from the same factors, so the optimiser searches over the kernel values
alone (length-scale, output scale, noise[, RQ alpha]). ``_collapsed_bound`` also gives
dF/d(kernel values) (formulas there) and the factors the posterior is built from
(``posterior._posterior``); the tests check both against autograd through GPyTorch's kernel
(``reference.SGPRModel.autograd_bound``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import blas, lapack

from gpnav.config import SGPConfig
from gpnav.mapping.background import background
from gpnav.mapping.sgp.hyperparameters import Hyperparameters, _kernel_values
from gpnav.mapping.sgp.kernel import _alpha_derivative, _profile_terms, _sq_dist
from gpnav.mapping.sgp.linalg import _cholesky, _frobenius, _solve_lower, _symmetric


@dataclass
class _FitData:
    """One fit's points, the mean's design matrix and the squared distances every bound
    evaluation of the fit shares (``sq_dist_uf`` in Fortran order, as the solves want it)."""

    x: np.ndarray  # (n, 2)
    y: np.ndarray  # (n,)
    u: np.ndarray  # (m, 2) inducing inputs
    design: np.ndarray  # (n, k): 1 (constant mean) or 1, x, y (linear mean)
    sq_dist_uu: np.ndarray  # (m, m)
    sq_dist_uf: np.ndarray  # (m, n)

    @classmethod
    def of(cls, x: ArrayLike, y: ArrayLike, u: ArrayLike, mean: str) -> _FitData:
        x, y, u = (np.asarray(v, dtype=np.float64) for v in (x, y, u))
        columns = [np.ones((len(x), 1))] + ([x] if mean == "linear" else [])
        return cls(x, y, u, np.hstack(columns), _sq_dist(u, u), _sq_dist(x, u).T)


# L, LB, c, B^-1, and c and the level of the constant mean fitted at the same kernel values
_Factors = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]


class _Bound(NamedTuple):
    """One evaluation of ``_collapsed_bound`` with its gradient: F (nats), the mean's
    coefficients, dF/d(kernel values) and the posterior's factors (L, LB, c = LB^-1 A r / sn,
    B^-1; c and the level of the best constant mean, ``_posterior``)."""

    value: float
    mean: np.ndarray
    gradient: np.ndarray
    factors: _Factors


def _collapsed_bound(
    data: _FitData,
    kernel: str,
    jitter: float,
    kernel_values: tuple[float, float, float, float | None],
    mean: np.ndarray | None = None,
) -> tuple[float, np.ndarray, Callable[[], tuple[np.ndarray, _Factors]]]:
    """Titsias' collapsed bound F (nats; see ``SGPRModel.collapsed_bound``) at the kernel values
    (length-scale, output scale, noise, RQ alpha or None) and the mean's coefficients ``mean``
    (k,), or at the best ones for those values when None: the mean enters F only through
    log N(y | H mean, S), S = Qff + sn^2 I, so its optimum is the generalised least-squares fit
    (H^T S^-1 H)^-1 H^T S^-1 y, exact, from the same factors. Returns F, the mean's
    coefficients and a function that gives dF/d(l, s, sn^2[, alpha]) and the factors the
    posterior is made of (``_posterior``) from the same factors: a line search's rejected
    steps need only F, which is about half the cost.

    The gradient is in closed form; with the mean at its optimum it is also the gradient of the
    profiled bound (envelope theorem). With K = Kuu, P = Kuf, M = sn^2 K + P P^T,
    alpha = M^-1 P r and residual r::

        dF/dK   = 1/2 L^-T (I - B^-1 - A A^T) L^-1 - 1/2 alpha alpha^T
        dF/dP   = L^-T (A - B^-1 A) / sn + alpha (r - P^T alpha)^T / sn^2
        dF/dsn2 = -(n - m) / (2 sn^2) - tr(B^-1) / (2 sn^2) + (r.r - r.P^T alpha) / (2 sn^4)
                  - |L^T alpha|^2 / (2 sn^2) + (n s - sn^2 sum A^2) / (2 sn^4)

    and the kernel hyperparameters through dK and dP (both s g(d2 / l^2), elementwise), plus
    dF/ds's direct -n / (2 sn^2) from the trace term. Inverses are triangular solves (LAPACK
    and BLAS through SciPy: faster than torch's MKL on AMD machines at these sizes); dF/dP is
    never formed (its rank-one part enters the sums as matrix-vector products): the cost is
    the three m x n products and a few elementwise passes.
    """
    ell, s, sn2, a_rq = kernel_values
    y, design = data.y, data.design
    n, m = len(y), len(data.sq_dist_uu)
    sn = math.sqrt(sn2)
    diagonal = np.diag_indices(m)
    g_uu, h_uu, d_uu = _profile_terms(kernel, data.sq_dist_uu, ell, a_rq)
    g_uf, h_uf, d_uf = _profile_terms(kernel, data.sq_dist_uf, ell, a_rq)
    kuu = s * g_uu
    kuu[diagonal] += s * jitter
    lu = _cholesky(kuu)
    a0 = _solve_lower(lu, g_uf)  # A = a0 s / sn
    scale = s / sn
    aat = _symmetric(blas.dsyrk(scale**2, a0, lower=1))
    b = aat.copy()
    b[diagonal] += 1.0
    lb = _cholesky(b)
    columns = np.column_stack([design, y])  # V = [H, y]
    av = (a0 @ columns) * scale  # A V
    cv = _solve_lower(lb, av)  # LB^-1 A V
    k = design.shape[1]
    if mean is None:
        gram = (columns.T @ columns - cv.T @ cv) / sn2  # V^T S^-1 V
        # least squares: a design of collinear points (all on a line, all at one place) is
        # singular, and any of its solutions draws the same mean at the points
        mean = np.linalg.lstsq(gram[:k, :k], gram[:k, k:], rcond=None)[0][:, 0]
    weights = np.append(-np.asarray(mean, dtype=np.float64), 1.0)  # r = V weights
    residual = columns @ weights
    ar = av @ weights
    c = (cv @ weights) / sn
    rr = float(residual @ residual)
    a2 = float(np.trace(aat))
    bound = (
        -0.5 * n * math.log(2.0 * math.pi)
        - 0.5 * n * math.log(sn2)
        - float(np.log(np.diag(lb)).sum())
        - 0.5 * rr / sn2
        + 0.5 * float(c @ c)
        - 0.5 * (n * s - sn2 * a2) / sn2
    )

    def gradient() -> tuple[np.ndarray, _Factors]:  # dF/d(kernel values), the factors
        b_inv, info = lapack.dpotri(lb, lower=1)
        if info != 0:
            raise np.linalg.LinAlgError(f"B^-1 failed (LAPACK info {info})")
        b_inv = _symmetric(b_inv)
        alpha = _solve_lower(lu, (b_inv @ ar)[:, None], transpose=True)[:, 0] / sn
        s_inv_r = (residual - s * (alpha @ g_uf)) / sn2  # S^-1 r
        # dF/dP = W + alpha s_inv_r^T with W = L^-T (I - B^-1) A / sn, in g_uf's layout: its
        # m x n product on a background thread while this one solves for dF/dK
        x = np.eye(m) - b_inv

        def dp_dense() -> np.ndarray:
            w = _solve_lower(lu, x, transpose=True)
            w *= s / sn2
            return (a0.T @ w.T).T  # Fortran order, as g_uf and h_uf: their sums need no copies

        pending = background().submit(dp_dense)
        # L^-T X L^-1 = L^-T (L^-T X)^T for the symmetric X = I - B^-1 - A A^T
        half = _solve_lower(lu, x - aat, transpose=True)
        g_k = _solve_lower(lu, half.T, transpose=True)
        g_k *= 0.5
        g_k -= 0.5 * np.outer(alpha, alpha)
        w_p = pending.result()

        def g_p_dot(other: np.ndarray) -> float:  # sum(dF/dP * other), other m x n
            return _frobenius(w_p, other) + float(alpha @ (other @ s_inv_r))

        d_noise = (
            -0.5 * (n - m) / sn2
            - 0.5 * float(np.trace(b_inv)) / sn2
            + 0.5 * (rr - s * float((g_uf @ residual) @ alpha)) / sn2**2
            - 0.5 * float(alpha @ kuu @ alpha) / sn2
            + 0.5 * (n * s - sn2 * a2) / sn2**2
        )
        d_scale = -0.5 * n / sn2 + _frobenius(g_k, kuu) / s + g_p_dot(g_uf)
        # dK/dl = s g'(d2) * (-2 d2 / l), the jitter does not depend on l
        d_length = -2.0 * s / ell * (_frobenius(g_k, h_uu) + g_p_dot(h_uf))
        grads = [d_length, d_scale, d_noise]
        if kernel == "rq":
            grads.append(
                s
                * (
                    _frobenius(g_k, _alpha_derivative(d_uu, g_uu, a_rq))
                    + g_p_dot(_alpha_derivative(d_uf, g_uf, a_rq))
                )
            )
        # the best constant mean at these kernel values (the design's first column is 1)
        gram_11 = (n - float(cv[:, 0] @ cv[:, 0])) / sn2
        level = (float(y.sum()) - float(cv[:, 0] @ cv[:, k])) / sn2 / gram_11
        c_level = (cv[:, k] - level * cv[:, 0]) / sn
        return np.array(grads), (lu, lb, c, b_inv, c_level, level)

    return bound, mean, gradient


def _bound_or_inf(data: _FitData, cfg: SGPConfig, h: Hyperparameters) -> float:
    """The collapsed bound (nats) at ``h``'s kernel values with the best mean for them; -inf
    where it cannot be evaluated (a Cholesky that fails)."""
    try:
        value = _collapsed_bound(data, cfg.kernel, cfg.jitter, _kernel_values(h))[0]
    except ValueError:  # a Cholesky that failed (LinAlgError)
        return -math.inf
    return value if math.isfinite(value) else -math.inf
