"""The SGP elevation model of one sequence of frames: fit each frame, predict the map.

A fit takes levelled points (n, 3), keeps at most ``max_points`` of them, chooses m inducing
inputs by farthest-point sampling (``inducing``), and maximises the collapsed bound
(``bound``) over the kernel values by BFGS (``optimiser``), warm-started from the previous
frame's values and curvature, with a check that those explain the new points at least as well
as the data's own cold-start values. Its posterior (``posterior``) comes from the bound's last
factors, or where they fail from a fresh evaluation at the learned, previous or default values
with more jitter. The prediction at q query points gives ``Prediction``: mean (q,), latent
variance (q,), mean gradient (q, 2) and the level mean (q,).
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import TYPE_CHECKING

import numpy as np
import torch

from gpnav.config import SGPConfig
from gpnav.errors import FitError
from gpnav.ingest.scan import finite_rows
from gpnav.mapping.background import background
from gpnav.mapping.sgp.bound import _bound_or_inf, _collapsed_bound, _FitData
from gpnav.mapping.sgp.hyperparameters import Hyperparameters, _kernel_values, _mean_coefficients
from gpnav.mapping.sgp.inducing import farthest_point_indices
from gpnav.mapping.sgp.optimiser import _learn, _square_matrix
from gpnav.mapping.sgp.posterior import Prediction, _posterior, _predict
from gpnav.mapping.sgp.threads import torch_threads

if TYPE_CHECKING:
    from gpnav.mapping.sgp.reference import SGPRModel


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
        learned, steps, posterior, ending = _learn(
            data, c, start, iterations, curvature, floor, warm=warm
        )
        restarted = learned is None
        if learned is None:  # afresh from the data's values, with the last frame's curvature
            start = default
            learned, more, posterior, ending = _learn(data, c, start, c.iterations, curvature)
            steps += more
        self._inverse_hessian = ending  # the next frame's curvature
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
            from gpnav.mapping.sgp.reference import SGPRModel  # GPyTorch, for this model only

            with torch_threads(self.config.torch_threads):
                x, y, u = (torch.from_numpy(np.ascontiguousarray(v)) for v in self._data)
                self._model = SGPRModel(x, y, u, self.config)
                self._model.set_hyperparameters(self.hyperparameters)
        return self._model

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
        if self._posterior is None or self.hyperparameters is None:
            raise FitError("the elevation model has not been fitted")
        with torch_threads(self.config.torch_threads):
            return _predict(self._posterior, self.hyperparameters, self.config.kernel, xy)
