"""Sparse GP elevation model: GPyTorch SGPR for the hyperparameters, a closed form for prediction.

The surface z = f(x, y) + eps over levelled points is modelled as

    f ~ GP(m, k),  eps ~ N(0, sigma_n^2),

with k one of SE (the paper's k_se), Matern 3/2, Matern 5/2 or rational quadratic, each scaled by
an output scale s, and m(p) = c + g . p a learned plane (``mean = "linear"``, the default: a
constant mean pulls the slope towards 0 at the rim of the data) or a constant c. The sparse
approximation is Titsias' SGPR (``gpytorch.kernels.InducingPointKernel``) with m inducing
inputs U taken from the data by farthest-point sampling.
Hyperparameters (length-scale l, output scale s, noise sigma_n^2, mean c and g; RQ's alpha)
are those of GPyTorch's kernel, mean and likelihood modules (their constraints bound the
search; ``SGPElevationMap.gpytorch_model`` builds a fit's model) and maximise Titsias'
collapsed bound. The mean is profiled out exactly (its generalised least-squares fit
for the kernel values, from the bound's own factors), so the search runs over the log kernel
values only; the bound and its gradient are computed in closed form (``_collapsed_bound``,
checked against autograd through GPyTorch's kernel in the tests). BFGS with box bounds and a
backtracking line search takes them to convergence; a persistent model warm-starts each frame
from the previous frame's values and the curvature its fit ended with (a 3 x 3 inverse Hessian,
recorded in the frame file), so a frame converges in a few evaluations (``bench_map.py
--convergence``) and a resumed sequence fits exactly as an uninterrupted one.

Prediction uses the same SGPR posterior in closed form (NumPy, float64), which is cheaper
than GPyTorch's prediction path and also gives the analytic gradient of the mean::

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

import functools
import math
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from contextlib import contextmanager
from dataclasses import asdict, dataclass, fields
from typing import NamedTuple

import gpytorch
import numpy as np
import torch
from gpytorch.constraints import GreaterThan, Interval
from numpy.typing import ArrayLike
from scipy.linalg import blas, lapack
from threadpoolctl import ThreadpoolController

from gpnav.config import SGPConfig
from gpnav.errors import ConfigError, FitError
from gpnav.ingest.scan import finite_rows
from gpnav.mapping.background import background

KERNELS = ("se", "matern32", "matern52", "rq")
_MAX_LENGTHSCALE_M = 50.0
_MAX_OUTPUTSCALE_M2 = 100.0
_MAX_NOISE_M2 = 100.0
_MIN_ALPHA, _MAX_ALPHA = 1e-2, 1e3  # the RQ kernel's shape
_LINE_SEARCH_STEPS = 10  # halvings of a quasi-Newton step before the fit stops
_PREDICT_ELEMENTS = 131072  # query x inducing values a block of the prediction: it stays in cache


@dataclass(frozen=True)
class Hyperparameters:
    """Fitted hyperparameters of one frame (``alpha`` only for the RQ kernel)."""

    lengthscale_m: float
    outputscale_m2: float
    noise_m2: float
    mean_m: float  # the mean function's value at the sensor (x = y = 0)
    mean_dzdx: float = 0.0  # the linear mean's gradient (0 for a constant mean)
    mean_dzdy: float = 0.0
    alpha: float | None = None

    def to_dict(self) -> dict[str, float]:
        return {k: v for k, v in asdict(self).items() if v is not None}

    def mean_at(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """The mean function m(p) = c + (dz/dx, dz/dy) . p at the points (x, y), m."""
        return self.mean_m + x_m * self.mean_dzdx + y_m * self.mean_dzdy


class Prediction(NamedTuple):
    """The posterior at q points: mean (m), latent variance (m^2), mean gradient (q, 2), and the
    mean of the same posterior about the best constant mean instead of the learned plane (m:
    the two agree where the data decide, and far from every point this one returns to the
    level of the ground, the other to the plane)."""

    mean: np.ndarray
    variance: np.ndarray
    gradient: np.ndarray
    level_mean: np.ndarray


@contextmanager
def torch_threads(count: int) -> Iterator[None]:
    """Run the block with ``count`` torch threads and as many BLAS threads (NumPy's and SciPy's
    OpenBLAS; 0: both unchanged), restoring the settings after."""
    previous = torch.get_num_threads()
    if count > 0 and count != previous:
        torch.set_num_threads(count)
    try:
        if count > 0:
            with _blas_threads().limit(limits=count, user_api="blas"):
                yield
        else:
            yield
    finally:
        if torch.get_num_threads() != previous:
            torch.set_num_threads(previous)


@functools.cache
def _blas_threads() -> ThreadpoolController:
    """The BLAS libraries loaded in this process (scanned once: 1 ms)."""
    return ThreadpoolController()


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


def _exp(x: np.ndarray) -> np.ndarray:
    """exp(x), elementwise, by torch (measured 2-3x NumPy's here) on a view of the same memory:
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


def _frobenius(x: np.ndarray, y: np.ndarray) -> float:
    """sum(x * y) of two matrices, without the product's temporary where both share a layout."""
    if x.flags.f_contiguous and y.flags.f_contiguous:
        x, y = x.T, y.T  # C-ordered views of the same values
    if x.flags.c_contiguous and y.flags.c_contiguous:
        return float(np.vdot(x, y))
    return float(np.sum(x * y))


def _cholesky(a: np.ndarray) -> np.ndarray:
    """The lower Cholesky factor of the symmetric ``a`` (its lower triangle is read), in
    Fortran order for the solves; LinAlgError where ``a`` is not positive definite."""
    factor, info = lapack.dpotrf(a, lower=1, clean=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"Cholesky failed (LAPACK info {info})")
    return factor


def _solve_lower(factor: np.ndarray, b: np.ndarray, transpose: bool = False) -> np.ndarray:
    """L^-1 b, or L^-T b with ``transpose``, for the lower triangular L = ``factor``
    (b (m, k); in Fortran order it is not copied on the way in)."""
    return blas.dtrsm(1.0, factor, b, lower=1, trans_a=int(transpose))


def _symmetric(lower: np.ndarray) -> np.ndarray:
    """The symmetric matrix whose lower triangle ``lower`` holds (its upper triangle is 0)."""
    full = lower + lower.T
    full[np.diag_indices(len(full))] *= 0.5
    return full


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
    and BLAS through SciPy: 1.5-3x torch's MKL on this AMD machine at these sizes); dF/dP is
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
        # dF/dP = W + alpha s_inv_r^T with W = L^-T (I - B^-1) A / sn, in g_uf's layout
        x = np.eye(m) - b_inv
        w = _solve_lower(lu, x, transpose=True)
        w *= s / sn2
        w_p = (a0.T @ w.T).T  # Fortran order, as g_uf and h_uf: their sums need no copies
        # L^-T X L^-1 = L^-T (L^-T X)^T for the symmetric X = I - B^-1 - A A^T
        half = _solve_lower(lu, x - aat, transpose=True)
        g_k = _solve_lower(lu, half.T, transpose=True)
        g_k *= 0.5
        g_k -= 0.5 * np.outer(alpha, alpha)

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
    LB^-1 A r / sn)."""
    both = np.column_stack([c, c_level])
    w, w_level = _solve_lower(lu, _solve_lower(lb, both, transpose=True), transpose=True).T
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(w_level)) and math.isfinite(level)):
        return None
    # var = s - diag(Ksu C Kus) with C = Kuu^-1 - L^-T B^-1 L^-1 = L^-T (I - B^-1) L^-1,
    # by two triangular solves: L^-T (L^-T X)^T for the symmetric X
    half = _solve_lower(lu, np.eye(len(u)) - b_inv, transpose=True)
    cov = _solve_lower(lu, half.T, transpose=True)
    return {"u": u, "c": 0.5 * (cov + cov.T), "w": w, "w_level": w_level, "level": np.array(level)}


def _quasi_newton_step(
    inverse_hessian: np.ndarray | None, grad: np.ndarray, blocked: np.ndarray
) -> np.ndarray:
    """The quasi-Newton step -H g over the values not held at a bound (``blocked``): the Newton
    step of the free values' own Hessian block (the inverse of the free block of H^-1); a
    steepest-descent step of at most 1 in any log value without curvature (None)."""
    free = ~blocked
    step = np.zeros_like(grad)
    if inverse_hessian is None:
        return np.where(free, -grad, 0.0) / max(1.0, float(np.max(np.abs(grad[free]))))
    hessian = np.linalg.inv(inverse_hessian)
    step[free] = -np.linalg.solve(hessian[np.ix_(free, free)], grad[free])
    return step


def _square_matrix(values: object) -> np.ndarray | None:
    """A frame file's ``inverse_hessian`` (a flat list) as a square matrix; None where it is
    missing or not a finite square (a fit without it starts from a scaled identity)."""
    try:
        flat = np.asarray(values, dtype=np.float64).ravel()
    except (TypeError, ValueError):
        return None
    size = math.isqrt(flat.size)
    if values is None or size == 0 or size * size != flat.size or not np.all(np.isfinite(flat)):
        return None
    return flat.reshape(size, size)


def _kernel_values(h: Hyperparameters) -> tuple[float, float, float, float | None]:
    """(length-scale, output scale, noise, RQ alpha or None) of ``h``, as ``_collapsed_bound``
    takes them."""
    return h.lengthscale_m, h.outputscale_m2, h.noise_m2, h.alpha


def _mean_coefficients(h: Hyperparameters, mean: str) -> np.ndarray:
    """The mean function's coefficients for the design matrix of ``_FitData``."""
    return np.array([h.mean_m, h.mean_dzdx, h.mean_dzdy] if mean == "linear" else [h.mean_m])


def _bound_or_inf(data: _FitData, cfg: SGPConfig, h: Hyperparameters) -> float:
    """The collapsed bound (nats) at ``h``'s kernel values with the best mean for them; -inf
    where it cannot be evaluated (a Cholesky that fails)."""
    try:
        value = _collapsed_bound(data, cfg.kernel, cfg.jitter, _kernel_values(h))[0]
    except ValueError:  # a Cholesky that failed (LinAlgError)
        return -math.inf
    return value if math.isfinite(value) else -math.inf


def _base_kernel(cfg: SGPConfig) -> gpytorch.kernels.Kernel:
    lengthscale = Interval(cfg.min_lengthscale_m, _MAX_LENGTHSCALE_M)
    if cfg.kernel == "se":
        return gpytorch.kernels.RBFKernel(lengthscale_constraint=lengthscale)
    if cfg.kernel in ("matern32", "matern52"):
        nu = 1.5 if cfg.kernel == "matern32" else 2.5
        return gpytorch.kernels.MaternKernel(nu=nu, lengthscale_constraint=lengthscale)
    return gpytorch.kernels.RQKernel(lengthscale_constraint=lengthscale)


class SGPRModel(gpytorch.models.ExactGP):
    """GPyTorch SGPR: a linear (plane) or constant mean, ``InducingPointKernel`` over a scaled
    base kernel.

    The inducing inputs are fixed (chosen from the data), the hyperparameters learned.
    """

    def __init__(self, x: torch.Tensor, y: torch.Tensor, inducing: torch.Tensor, cfg: SGPConfig):
        likelihood = gpytorch.likelihoods.GaussianLikelihood(
            noise_constraint=GreaterThan(cfg.min_noise_m2)
        )
        super().__init__(x, y, likelihood)
        self.cfg = cfg
        if cfg.mean == "linear":
            self.mean_module = gpytorch.means.LinearMean(2)
        else:
            self.mean_module = gpytorch.means.ConstantMean()
        self.scaled = gpytorch.kernels.ScaleKernel(
            _base_kernel(cfg),
            outputscale_constraint=Interval(cfg.min_outputscale_m2, _MAX_OUTPUTSCALE_M2),
        )
        self.covar_module = gpytorch.kernels.InducingPointKernel(
            self.scaled, inducing_points=inducing, likelihood=likelihood
        )
        self.covar_module.inducing_points.requires_grad_(False)
        self.double()

    def forward(self, inputs: torch.Tensor) -> gpytorch.distributions.MultivariateNormal:
        return gpytorch.distributions.MultivariateNormal(
            self.mean_module(inputs), self.covar_module(inputs)
        )

    def collapsed_bound(self, x: torch.Tensor, y: torch.Tensor, u: torch.Tensor) -> float:
        """Titsias' collapsed evidence lower bound F (nats) of heights y (n,) at x (n, 2), with
        inducing inputs u (m, 2), at the values of GPyTorch's kernel, mean and likelihood
        modules::

            F = log N(y | m(X), Qff + sn^2 I) - tr(Kff - Qff) / (2 sn^2),  Qff = Kfu Kuu^-1 Kuf

        in O(n m^2) with A = L^-1 Kuf / sn (L = chol Kuu), B = I + A A^T = LB LB^T and
        c = LB^-1 A r / sn: log|Qff + sn^2 I| = n log sn^2 + 2 sum log diag LB,
        r^T (Qff + sn^2 I)^-1 r = (r.r - c.c) / sn^2, tr Qff = sn^2 sum A^2. The same objective
        as GPyTorch's SGPR marginal log likelihood (times n), without its dense n x n path
        (``_collapsed_bound``, which also gives its gradient in closed form).
        """
        h = self.hyperparameters()
        data = _FitData.of(x, y, u, self.cfg.mean)
        mean = _mean_coefficients(h, self.cfg.mean)
        return _collapsed_bound(data, self.cfg.kernel, self.cfg.jitter, _kernel_values(h), mean)[0]

    def autograd_bound(self, x: torch.Tensor, y: torch.Tensor, u: torch.Tensor) -> torch.Tensor:
        """The same bound from GPyTorch's kernel forward and plain torch ops, for autograd to
        differentiate through the Cholesky factors: the reference the closed form is checked
        (tests) and timed (``benchmarks/bench_map.py --gradient``) against."""
        s, noise = self.scaled.outputscale, self.likelihood.noise.squeeze()
        base = self.scaled.base_kernel
        eye = torch.eye(len(u), dtype=x.dtype)
        lu = torch.linalg.cholesky(s * base.forward(u, u) + self.cfg.jitter * s * eye)
        a = torch.linalg.solve_triangular(lu, s * base.forward(u, x), upper=False) / noise.sqrt()
        lb = torch.linalg.cholesky(eye + a @ a.T)
        r = y - self.mean_module(x)
        c = torch.linalg.solve_triangular(lb, (a @ r)[:, None], upper=False)[:, 0] / noise.sqrt()
        n = len(y)
        return (
            -0.5 * n * math.log(2.0 * math.pi)
            - 0.5 * n * noise.log()
            - lb.diagonal().log().sum()
            - 0.5 * (r @ r) / noise
            + 0.5 * (c @ c)
            - 0.5 * (n * s - noise * (a * a).sum()) / noise
        )

    def hyperparameters(self) -> Hyperparameters:
        base = self.scaled.base_kernel
        if self.cfg.mean == "linear":
            dzdx, dzdy = (float(v) for v in self.mean_module.weights.detach().ravel())
            mean = {
                "mean_m": float(self.mean_module.bias.item()),
                "mean_dzdx": dzdx,
                "mean_dzdy": dzdy,
            }
        else:
            mean = {"mean_m": float(self.mean_module.constant.item())}
        return Hyperparameters(
            lengthscale_m=float(base.lengthscale.item()),
            outputscale_m2=float(self.scaled.outputscale.item()),
            noise_m2=float(self.likelihood.noise.item()),
            **mean,
            alpha=float(base.alpha.item()) if self.cfg.kernel == "rq" else None,
        )

    def set_hyperparameters(self, h: Hyperparameters) -> None:
        """Set ``h``, nudged inside the constraints' open intervals."""
        cfg, base = self.cfg, self.scaled.base_kernel
        base.lengthscale = float(
            np.clip(h.lengthscale_m, cfg.min_lengthscale_m * 1.01, 0.99 * _MAX_LENGTHSCALE_M)
        )
        self.scaled.outputscale = float(
            np.clip(h.outputscale_m2, cfg.min_outputscale_m2 * 1.01, 0.99 * _MAX_OUTPUTSCALE_M2)
        )
        self.likelihood.noise = max(h.noise_m2, cfg.min_noise_m2 * 1.01)
        with torch.no_grad():
            if cfg.mean == "linear":
                self.mean_module.weights.copy_(torch.tensor([[h.mean_dzdx], [h.mean_dzdy]]))
                self.mean_module.bias.fill_(h.mean_m)
            else:
                self.mean_module.constant.fill_(h.mean_m)
        if cfg.kernel == "rq":
            base.alpha = h.alpha if h.alpha is not None else 1.0


class SGPElevationMap:
    """The SGP elevation model of one sequence: ``fit(points)`` then ``predict(xy)``.

    Keep one instance across frames: each fit warm-starts from the previous frame's
    hyperparameters and the quasi-Newton curvature its fit ended with (at most
    ``cfg.warm_iterations`` iterations, ``cfg.iterations`` cold).
    """

    def __init__(self, config: SGPConfig | None = None) -> None:
        self.config = config or SGPConfig()
        self._model: SGPRModel | None = None
        self._posterior: dict[str, np.ndarray] | None = None
        self._data: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._inverse_hessian: np.ndarray | None = None
        self.hyperparameters: Hyperparameters | None = None
        self.fit_info: dict[str, float | int | bool | list[float]] = {}

    def reset(self) -> None:
        """Forget the warm start: the next fit starts cold."""
        self._model = None
        self._inverse_hessian = None
        self.hyperparameters = None

    def warm_start(self, hyperparameters: Hyperparameters | dict[str, float]) -> None:
        """Start the next fit from these values, as if the previous frame had fitted them.

        A dict is a frame file's ``hyperparameters``; its ``inverse_hessian`` (``fit_info``'s)
        carries the optimiser's curvature on. A warm fit depends only on these and the new
        points, so a resumed sequence maps exactly as an uninterrupted one.
        """
        self._inverse_hessian = None
        if isinstance(hyperparameters, dict):
            self._inverse_hessian = _square_matrix(hyperparameters.get("inverse_hessian"))
            names = {f.name for f in fields(Hyperparameters)}
            hyperparameters = Hyperparameters(
                **{k: v for k, v in hyperparameters.items() if k in names}
            )
        self.hyperparameters = hyperparameters

    def _default_hyperparameters(self, points: np.ndarray) -> Hyperparameters:
        """Cold-start values from the data: the least-squares plane (or mean), the residual
        variance as output scale and a tenth of it as noise."""
        c = self.config
        if c.mean == "linear":
            design = np.column_stack([np.ones(len(points)), points[:, :2]])
            coef = np.linalg.lstsq(design, points[:, 2], rcond=None)[0]
        else:
            coef = np.array([np.mean(points[:, 2]), 0.0, 0.0])
        residual = points[:, 2] - coef[0] - points[:, :2] @ coef[1:]
        return Hyperparameters(
            lengthscale_m=c.initial_lengthscale_m,
            outputscale_m2=max(float(np.var(residual)), c.min_outputscale_m2),
            noise_m2=max(0.1 * float(np.var(residual)), 10.0 * c.min_noise_m2),
            mean_m=float(coef[0]),
            mean_dzdx=float(coef[1]),
            mean_dzdy=float(coef[2]),
            alpha=1.0 if c.kernel == "rq" else None,
        )

    def fit(self, points: np.ndarray) -> Hyperparameters:
        """Fit the model to levelled points (n, 3) in metres; returns the hyperparameters.

        Raises ``FitError`` when fewer than ``min_points`` finite points remain or no
        hyperparameters (learned, previous or default) give a positive-definite posterior.
        """
        with torch_threads(self.config.torch_threads):
            return self._fit(points)

    def _fit(self, points: np.ndarray) -> Hyperparameters:
        c = self.config
        pts = finite_rows(np.asarray(points, dtype=np.float64).reshape(-1, 3))
        if len(pts) < c.min_points:
            raise FitError(
                f"only {len(pts)} finite points, at least {c.min_points} are needed to fit the map"
            )
        rng = np.random.default_rng(c.seed)
        if 0 < c.max_points < len(pts):
            pts = pts[rng.choice(len(pts), c.max_points, replace=False)]
        inducing = pts[farthest_point_indices(pts[:, :2], c.inducing_points, rng), :2]
        data = _FitData.of(pts[:, :2], pts[:, 2], inducing, c.mean)

        default = self._default_hyperparameters(pts)
        warm = self.hyperparameters is not None
        start, iterations = (
            (self.hyperparameters, c.warm_iterations) if warm else (default, c.iterations)
        )
        curvature = self._inverse_hessian if warm else None
        # the last frame's values must explain these points at least as well as the data's own
        # (measured: noise at its floor over flat ground, then a pit's rim in view; from there a
        # line search leapt to lengthscale and output scale at their bounds), else start afresh
        floor = background().submit(_bound_or_inf, data, c, default) if warm else None
        learned, steps, posterior = self._learn(data, start, iterations, curvature, floor)
        restarted = learned is None
        if learned is None:  # afresh from the data's values, with the last frame's curvature
            start = default
            learned, more, posterior = self._learn(data, start, c.iterations, curvature)
            steps += more
        h, fallback = learned, False
        if posterior is None:  # the learned values' own factors failed: fall back
            for h in dict.fromkeys((learned, start, default)):
                posterior = self._closed_form(data, h)
                if posterior is not None:
                    break
                fallback = True
            else:
                self.reset()
                raise FitError(f"no positive-definite SGP posterior for {len(pts)} points")
        self._posterior = posterior
        self._data = (data.x, data.y, data.u)
        self._model = None  # built from these on demand (``gpytorch_model``)
        self.hyperparameters = h
        self.fit_info = {
            "points": len(pts),
            "inducing": len(data.u),
            "evaluations": steps,
            "warm": warm,
            "restarted": restarted,
            "fallback": fallback,
        }
        if self._inverse_hessian is not None:
            self.fit_info["inverse_hessian"] = [float(v) for v in self._inverse_hessian.ravel()]
        return h

    def gpytorch_model(self) -> SGPRModel:
        """The GPyTorch SGPR model of the last fit: its points, inducing inputs and
        hyperparameters. Built on demand: the fit and the prediction do not need it."""
        if self._data is None or self.hyperparameters is None:
            raise FitError("the elevation model has not been fitted")
        if self._model is None:
            with torch_threads(self.config.torch_threads):
                x, y, u = (torch.from_numpy(np.ascontiguousarray(v)) for v in self._data)
                self._model = SGPRModel(x, y, u, self.config)
                self._model.set_hyperparameters(self.hyperparameters)
        return self._model

    def _log_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Box bounds of the log hyperparameters (length-scale, output scale, noise[, alpha]):
        GPyTorch's constraints, just inside their open intervals."""
        c = self.config
        lower = [c.min_lengthscale_m, c.min_outputscale_m2, c.min_noise_m2]
        upper = [_MAX_LENGTHSCALE_M, _MAX_OUTPUTSCALE_M2, _MAX_NOISE_M2]
        if c.kernel == "rq":
            lower.append(_MIN_ALPHA)
            upper.append(_MAX_ALPHA)
        return np.log(np.array(lower) * 1.01), np.log(np.array(upper) * 0.99)

    def _learn(
        self,
        data: _FitData,
        start: Hyperparameters,
        iterations: int,
        inverse_hessian: np.ndarray | None,
        floor: Future[float] | None = None,
    ) -> tuple[Hyperparameters | None, int, dict[str, np.ndarray] | None]:
        """Maximise the collapsed bound, the mean profiled out exactly, over the log kernel
        values (length-scale, output scale, noise[, RQ alpha]) by BFGS with box bounds and a
        backtracking (Armijo) line search, from ``start`` and the curvature ``inverse_hessian``
        (None: a scaled identity), for at most ``iterations`` iterations or until the gradient
        (``tolerance_grad``) or the next step's predicted gain (``tolerance_change``, both per
        point) is small; the latter only once a full step's actual gain came within a factor 2
        of its prediction (the curvature carried over from the last frame was learned on other
        points). The curvature it ends with is kept for the next frame. Returns (the values,
        bound evaluations, their posterior from the last evaluation's factors or None); values
        None when the bound at ``start`` (nats; -inf where it cannot be evaluated) lies below
        the one ``floor`` gives. ``floor`` is computed on another thread meanwhile: it is
        checked after each iteration once it is there, and at the end.
        """
        c = self.config
        n = len(data.y)
        lower, upper = self._log_bounds()
        start_values = _kernel_values(start)
        theta = np.log([v if v is not None else 1.0 for v in start_values][: len(lower)])
        theta = np.clip(theta, lower, upper)
        evaluations = 0

        def evaluate(t: np.ndarray) -> tuple[float, Callable[[], tuple[np.ndarray, _Bound] | None]]:
            """-F / n at the log values ``t`` (inf: not evaluable) and a function that completes
            it with its gradient over them and the bound (None where that is not evaluable)."""
            nonlocal evaluations
            evaluations += 1
            values = np.exp(t)
            alpha = float(values[3]) if c.kernel == "rq" else None
            try:
                value, mean, finish = _collapsed_bound(
                    data, c.kernel, c.jitter, (*map(float, values[:3]), alpha)
                )
            except ValueError:  # a Cholesky that failed (LinAlgError)
                return math.inf, lambda: None
            if not math.isfinite(value):
                return math.inf, lambda: None

            def complete() -> tuple[np.ndarray, _Bound] | None:
                try:
                    gradient, factors = finish()
                except ValueError:
                    return None
                if not np.all(np.isfinite(gradient)):
                    return None
                return -gradient * values / n, _Bound(value, mean, gradient, factors)

            return -value / n, complete

        loss, complete = evaluate(theta)
        completed = complete()
        if completed is None:  # the start's bound or its gradient cannot be evaluated
            loss = math.inf
        grad, result = completed or (np.zeros_like(theta), None)
        start_bound = -loss * n

        def below_floor(wait: bool) -> bool:
            if floor is None or not (wait or floor.done()):
                return False
            return start_bound < floor.result()

        if result is None:  # not evaluable at the start: the start stands, for the fallbacks
            if below_floor(wait=True):
                return None, evaluations, None
            self._inverse_hessian = None
            return start, evaluations, None
        h_inv = inverse_hessian
        if h_inv is not None and h_inv.shape != (len(theta), len(theta)):
            h_inv = None
        modelled = False  # the last step's actual gain matched the quadratic model's
        for _ in range(iterations):
            if below_floor(wait=False):
                return None, evaluations, None
            blocked = ((theta <= lower) & (grad > 0)) | ((theta >= upper) & (grad < 0))
            g_free = np.where(blocked, 0.0, grad)
            if np.max(np.abs(g_free)) <= c.tolerance_grad:
                break
            scaled = h_inv is None
            step = _quasi_newton_step(h_inv, grad, blocked)
            gain = -float(step @ g_free)
            if gain <= 0.0:  # not a descent direction: forget the curvature
                h_inv, scaled = None, True
                step = _quasi_newton_step(None, grad, blocked)
                gain = -float(step @ g_free)
            if modelled and 0.5 * gain < c.tolerance_change:
                break
            t = 1.0
            for _ in range(_LINE_SEARCH_STEPS):
                candidate = np.clip(theta + t * step, lower, upper)
                new_loss, complete = evaluate(candidate)
                # the gradient only where the step is taken: a rejected step costs half
                if new_loss <= loss + 1e-4 * float(grad @ (candidate - theta)):
                    completed = complete()
                    if completed is not None:
                        new_grad, new_result = completed
                        break
                t *= 0.5
            else:
                break  # no decrease along the step: the values stand
            # the curvature of the free values only: a blocked one's gradient is not its slope
            s_vec, y_vec = candidate - theta, np.where(blocked, 0.0, new_grad - grad)
            sy = float(s_vec @ y_vec)
            if sy > 1e-12:
                if scaled:  # the first curvature pair sets the scale (Nocedal and Wright, 6.20)
                    h_inv = np.eye(len(theta)) * sy / float(y_vec @ y_vec)
                rho = 1.0 / sy
                v = np.eye(len(theta)) - rho * np.outer(s_vec, y_vec)
                h_inv = v @ h_inv @ v.T + rho * np.outer(s_vec, s_vec)
            predicted = -float(grad @ (candidate - theta)) - 0.5 * t * t * gain
            modelled = t == 1.0 and 0.5 * predicted <= loss - new_loss <= 2.0 * predicted
            theta, loss, grad, result = candidate, new_loss, new_grad, new_result
        if below_floor(wait=True):
            return None, evaluations, None
        self._inverse_hessian = h_inv
        values = np.exp(theta)
        coefs = [float(v) for v in result.mean]
        slope = coefs[1:] if c.mean == "linear" else [0.0, 0.0]
        return (
            Hyperparameters(
                lengthscale_m=float(values[0]),
                outputscale_m2=float(values[1]),
                noise_m2=float(values[2]),
                mean_m=coefs[0],
                mean_dzdx=slope[0],
                mean_dzdy=slope[1],
                alpha=float(values[3]) if c.kernel == "rq" else None,
            ),
            evaluations,
            _posterior(data.u, *result.factors),
        )

    def bound(self, hyperparameters: Hyperparameters | None = None) -> float:
        """The collapsed bound per point (nats) of the last fit's points at ``hyperparameters``
        (default: the fitted ones), to compare a fit with a converged one."""
        model = self.gpytorch_model()
        x, y, u = model.train_inputs[0], model.train_targets, model.covar_module.inducing_points
        with torch.no_grad(), torch_threads(self.config.torch_threads):
            model.set_hyperparameters(hyperparameters or self.hyperparameters)
            value = float(model.collapsed_bound(x, y, u)) / len(y)
            model.set_hyperparameters(self.hyperparameters)
        return value

    def _closed_form(self, data: _FitData, h: Hyperparameters) -> dict[str, np.ndarray] | None:
        """The SGPR posterior at ``h`` (its mean too) from the bound's own factors, with more
        jitter where the Cholesky fails; None if none is positive definite and finite."""
        if not all(math.isfinite(v) for v in h.to_dict().values()):
            return None
        c, mean = self.config, _mean_coefficients(h, self.config.mean)
        for jitter in (c.jitter, 1e-5, 1e-4, 1e-3):
            try:
                finish = _collapsed_bound(data, c.kernel, jitter, _kernel_values(h), mean)[2]
                factors = finish()[1]
            except ValueError:  # a Cholesky that failed (LinAlgError)
                continue
            return _posterior(data.u, *factors)
        return None

    def predict(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Posterior mean (q,) m, latent variance (q,) m^2 and mean gradient (q, 2) at ``xy``."""
        return self.predict_all(xy)[:3]

    def predict_all(self, xy: np.ndarray) -> Prediction:
        """``predict``'s three arrays and the posterior mean about the best constant mean."""
        with torch_threads(self.config.torch_threads):
            return self._predict(xy)

    def _predict(self, xy: np.ndarray) -> Prediction:
        if self._posterior is None or self.hyperparameters is None:
            raise FitError("the elevation model has not been fitted")
        h, p = self.hyperparameters, self._posterior
        kernel, s, inv_l2 = self.config.kernel, h.outputscale_m2, 1.0 / h.lengthscale_m**2
        xq = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
        # sums over the inducing points as matrix-vector products: w, w times u's x and y, and
        # the weights about the constant mean
        wu = np.column_stack([p["w"], p["w"][:, None] * p["u"], p["w_level"]])
        mean_gradient = np.array([h.mean_dzdx, h.mean_dzdy])
        means, variances, grads, level_means = [], [], [], []
        rows = max(64, _PREDICT_ELEMENTS // len(p["u"]))  # 1.4x one block of 2500 x 100
        for start in range(0, max(len(xq), 1), rows):
            xs = xq[start : start + rows]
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
            means.append(h.mean_at(xs[:, 0], xs[:, 1]) + s * gwu[:, 0])
            level_means.append(float(p["level"]) + s * gwu[:, 3])
            quadratic = np.einsum("qm,qm->q", g @ p["c"], g)
            variances.append(np.maximum(s - (s * s) * quadratic, 0.0))
            # d k(x*, u_j) / d x* = s g'(d2) * 2 (x* - u_j) / l^2
            grads.append((2.0 * s * inv_l2) * (xs * dgwu[:, :1] - dgwu[:, 1:]) + mean_gradient)
        return Prediction(
            np.concatenate(means),
            np.concatenate(variances),
            np.concatenate(grads),
            np.concatenate(level_means),
        )
