"""The fitted hyperparameters of one frame and the box the search keeps them in.

A fit's values are the SE / Matern / RQ kernel's length-scale l (m), the output scale s (m^2),
the noise sigma_n^2 (m^2), RQ's shape alpha, and the mean function's coefficients: the linear
mean m(p) = c + g . p (c the value at the sensor, g = (dz/dx, dz/dy)) or a constant c. The
upper limits below (the lower ones are ``SGPConfig``'s) are the intervals of GPyTorch's
constraints on its kernel and likelihood modules (``reference.SGPRModel``) and the box the
optimiser searches in (``optimiser._log_bounds``).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

_MAX_LENGTHSCALE_M = 50.0
_MAX_OUTPUTSCALE_M2 = 100.0
_MAX_NOISE_M2 = 100.0
_MIN_ALPHA, _MAX_ALPHA = 1e-2, 1e3  # the RQ kernel's shape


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


def _kernel_values(h: Hyperparameters) -> tuple[float, float, float, float | None]:
    """(length-scale, output scale, noise, RQ alpha or None) of ``h``, as ``_collapsed_bound``
    takes them."""
    return h.lengthscale_m, h.outputscale_m2, h.noise_m2, h.alpha


def _mean_coefficients(h: Hyperparameters, mean: str) -> np.ndarray:
    """The mean function's coefficients for the design matrix of ``_FitData``."""
    return np.array([h.mean_m, h.mean_dzdx, h.mean_dzdy] if mean == "linear" else [h.mean_m])
