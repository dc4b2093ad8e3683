"""The GPyTorch SGPR model of a fit: the reference the closed form is checked against.

The hyperparameters are those of GPyTorch's modules: ``LinearMean`` (c, g) or ``ConstantMean``
(c), ``ScaleKernel`` (s) over ``RBFKernel`` / ``MaternKernel`` / ``RQKernel`` (l[, alpha]),
``GaussianLikelihood`` (sn^2), with Titsias' approximation as ``InducingPointKernel`` over U
(m, 2). Their constraints are the box the optimiser searches in (``hyperparameters``'s limits,
``optimiser._log_bounds``). The fit and the prediction never build this model:
``SGPElevationMap.gpytorch_model`` does, on demand, for ``SGPElevationMap.bound``, the tests
(the bound and its gradient against autograd, ``SGPRModel.autograd_bound``; the posterior
against GPyTorch's prediction) and ``benchmarks/bench_map.py``.
"""

from __future__ import annotations

import math

import gpytorch
import numpy as np
import torch
from gpytorch.constraints import GreaterThan, Interval

from gpnav.config import SGPConfig
from gpnav.mapping.sgp.bound import _collapsed_bound, _FitData
from gpnav.mapping.sgp.hyperparameters import (
    _MAX_LENGTHSCALE_M,
    _MAX_OUTPUTSCALE_M2,
    Hyperparameters,
    _kernel_values,
    _mean_coefficients,
)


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
