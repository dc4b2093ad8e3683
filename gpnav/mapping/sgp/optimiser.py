"""BFGS with box bounds over the log kernel values, warm-started from the last frame.

The search runs over theta = log(l, s, sn^2[, alpha]) (3 or 4 values) inside the box of
``_log_bounds`` and minimises -F / n, F the collapsed bound with the mean profiled out
(``bound._collapsed_bound``); by the chain rule d(-F/n)/d(theta) = -(dF/d values) * values / n.
Each iteration takes the quasi-Newton step p = -H g over the values not held at a bound,
shortened to at most ``_MAX_LOG_STEP`` in any value, halves it until Armijo's condition
-F/n (theta') <= -F/n (theta) + 1e-4 g . (theta' - theta) holds for theta' = clip(theta + t p)
(a rejected step costs only the bound, not its gradient), and updates the inverse Hessian H
(3 x 3 or 4 x 4) by BFGS with s = theta' - theta and y the change of the free values'
gradient::

    H <- (I - rho s y^T) H (I - rho y s^T) + rho s s^T,  rho = 1 / (s . y),

its first pair setting the scale of an identity start (Nocedal and Wright, 6.20). A persistent
model warm-starts each frame from the previous frame's values and the curvature its fit ended
with (recorded in the frame file, ``_square_matrix``), so a frame converges in a few
evaluations (``bench_map.py --convergence``) and a resumed sequence fits exactly as an
uninterrupted one.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import Future

import numpy as np

from gpnav.config import SGPConfig
from gpnav.mapping.sgp.bound import _Bound, _collapsed_bound, _FitData
from gpnav.mapping.sgp.hyperparameters import (
    _MAX_ALPHA,
    _MAX_LENGTHSCALE_M,
    _MAX_NOISE_M2,
    _MAX_OUTPUTSCALE_M2,
    _MIN_ALPHA,
    Hyperparameters,
    _kernel_values,
)
from gpnav.mapping.sgp.posterior import _posterior

_LINE_SEARCH_STEPS = 10  # halvings of a quasi-Newton step before the fit stops
_MAX_LOG_STEP = 5.0  # the longest step in any log value (a factor e^5) a line search starts from


def _log_bounds(cfg: SGPConfig) -> tuple[np.ndarray, np.ndarray]:
    """Box bounds of the log hyperparameters (length-scale, output scale, noise[, alpha]):
    GPyTorch's constraints, just inside their open intervals."""
    lower = [cfg.min_lengthscale_m, cfg.min_outputscale_m2, cfg.min_noise_m2]
    upper = [_MAX_LENGTHSCALE_M, _MAX_OUTPUTSCALE_M2, _MAX_NOISE_M2]
    if cfg.kernel == "rq":
        lower.append(_MIN_ALPHA)
        upper.append(_MAX_ALPHA)
    return np.log(np.array(lower) * 1.01), np.log(np.array(upper) * 0.99)


def _learn(
    data: _FitData,
    cfg: SGPConfig,
    start: Hyperparameters,
    iterations: int,
    inverse_hessian: np.ndarray | None,
    floor: Future[float] | None = None,
    warm: bool = False,
) -> tuple[Hyperparameters | None, int, dict[str, np.ndarray] | None, np.ndarray | None]:
    """Maximise the collapsed bound, the mean profiled out exactly, over the log kernel
    values (length-scale, output scale, noise[, RQ alpha]) by BFGS with box bounds and a
    backtracking (Armijo) line search, from ``start`` and the curvature ``inverse_hessian``
    (None: a scaled identity), for at most ``iterations`` iterations or until the gradient
    (``tolerance_grad``) or the next step's predicted gain (``tolerance_change``, both per
    point) is small; the latter only once a full step's actual gain came within a factor 2
    of its prediction (the curvature carried over from the last frame was learned on other
    points). A ``warm`` fit (from the last frame's values and curvature) stops at
    ``warm_tolerance_change`` instead, tested from the first step: a small predicted gain at
    the new points says they moved the optimum little, and the last values stand with their
    posterior after one evaluation. Returns (the values, bound evaluations, their posterior
    from the last evaluation's factors or None, the curvature it ends with: the next
    frame's); values None
    when the bound at ``start`` (nats; -inf where it cannot be evaluated) lies below
    the one ``floor`` gives. ``floor`` is computed on another thread meanwhile: it is
    checked after each iteration once it is there, and at the end.
    """
    n = len(data.y)
    lower, upper = _log_bounds(cfg)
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
        alpha = float(values[3]) if cfg.kernel == "rq" else None
        try:
            value, mean, finish = _collapsed_bound(
                data, cfg.kernel, cfg.jitter, (*map(float, values[:3]), alpha)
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
            return None, evaluations, None, None
        return start, evaluations, None, None
    h_inv = inverse_hessian
    if h_inv is not None and h_inv.shape != (len(theta), len(theta)):
        h_inv = None
    tolerance = cfg.warm_tolerance_change if warm else cfg.tolerance_change
    modelled = warm and h_inv is not None  # the last step's gain matched the quadratic model's
    for _ in range(iterations):
        if below_floor(wait=False):
            return None, evaluations, None, None
        blocked = ((theta <= lower) & (grad > 0)) | ((theta >= upper) & (grad < 0))
        g_free = np.where(blocked, 0.0, grad)
        if np.max(np.abs(g_free)) <= cfg.tolerance_grad:
            break
        scaled = h_inv is None
        step = _quasi_newton_step(h_inv, grad, blocked)
        gain = -float(step @ g_free)
        if gain <= 0.0:  # not a descent direction: forget the curvature
            h_inv, scaled = None, True
            step = _quasi_newton_step(None, grad, blocked)
            gain = -float(step @ g_free)
        if modelled and 0.5 * gain < tolerance:
            break
        # curvature learned where a value sat at its bound can send the step far out of the box,
        # where its clipped image rises for every halving: the search starts from a step whose
        # longest component is at most _MAX_LOG_STEP
        longest = float(np.max(np.abs(step)))
        capped = longest > _MAX_LOG_STEP
        if capped:
            step *= _MAX_LOG_STEP / longest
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
        modelled = t == 1.0 and not capped and 0.5 * predicted <= loss - new_loss <= 2.0 * predicted
        theta, loss, grad, result = candidate, new_loss, new_grad, new_result
    if below_floor(wait=True):
        return None, evaluations, None, None
    values = np.exp(theta)
    coefs = [float(v) for v in result.mean]
    slope = coefs[1:] if cfg.mean == "linear" else [0.0, 0.0]
    return (
        Hyperparameters(
            lengthscale_m=float(values[0]),
            outputscale_m2=float(values[1]),
            noise_m2=float(values[2]),
            mean_m=coefs[0],
            mean_dzdx=slope[0],
            mean_dzdy=slope[1],
            alpha=float(values[3]) if cfg.kernel == "rq" else None,
        ),
        evaluations,
        _posterior(data.u, *result.factors),
        h_inv,
    )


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
