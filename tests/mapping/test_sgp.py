"""The SGP elevation model on real GPyTorch: closed form, robustness, warm starts."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import gpytorch
import numpy as np
import pytest
import torch

from gpnav.config import SGPConfig
from gpnav.errors import ConfigError, FitError
from gpnav.mapping.sgp import KERNELS, Hyperparameters, SGPElevationMap
from gpnav.mapping.sgp.bound import _collapsed_bound, _FitData
from gpnav.mapping.sgp.hyperparameters import _kernel_values, _mean_coefficients
from gpnav.mapping.sgp.inducing import farthest_point_indices
from gpnav.mapping.sgp.optimiser import _learn
from gpnav.mapping.sgp.reference import SGPRModel


def _bumpy_points(n: int = 400, seed: int = 1) -> np.ndarray:
    rng = np.random.default_rng(seed)
    xy = rng.uniform(-4.0, 4.0, size=(n, 2))
    z = 0.3 * np.sin(0.8 * xy[:, 0]) * np.cos(0.6 * xy[:, 1]) + rng.normal(0, 0.01, n)
    return np.column_stack([xy, z])


def _config(kernel: str, **changes: object) -> SGPConfig:
    return dataclasses.replace(
        SGPConfig(kernel=kernel, inducing_points=40, iterations=15), **changes
    )


@pytest.mark.parametrize("mean", ["linear", "constant"])
@pytest.mark.parametrize("kernel", KERNELS)
def test_closed_form_posterior_matches_gpytorch(kernel: str, mean: str) -> None:
    points = _bumpy_points()
    points[:, 2] += 0.1 * points[:, 0]
    # The posterior at given hyperparameters is compared, so a short fit serves: at the optimum
    # the learned length-scale leaves Kuu conditioned badly enough that GPyTorch's own float64
    # path drifts by millimetres, while the dense reference below still agrees to 1e-7.
    model = SGPElevationMap(_config(kernel, mean=mean, iterations=2))
    model.fit(points)
    query = np.random.default_rng(2).uniform(-6.0, 6.0, size=(300, 2))
    mean, variance, _ = model.predict(query)

    # GPyTorch's eval mode adds diag(K - Q) to the training covariance too (FITC-like); without
    # it, its posterior is the Titsias/DTC one we compute, whose variance adds k** - Q** back.
    gp = model.gpytorch_model()
    gp.eval()
    xq = torch.from_numpy(query)
    with torch.no_grad(), gpytorch.settings.sgpr_diagonal_correction(False):
        latent = gp(xq)
        prior_gap = gp.scaled(xq, diag=True) - gp.covar_module(xq).diagonal()
    # GPyTorch's SGPR prediction strategy differs by ~1e-4 in float64; a millimetre is the bar
    np.testing.assert_allclose(mean, latent.mean.numpy(), atol=1e-3)
    np.testing.assert_allclose(variance, (latent.variance + prior_gap).numpy(), atol=1e-3)

    # and exactly the textbook DTC posterior, computed densely with numpy
    h = model.hyperparameters
    xu = model._posterior["u"]
    x, z = points[:, :2], points[:, 2]

    def k(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return h.outputscale_m2 * np.asarray(
            _unit_kernel(
                kernel, ((a[:, None] - b[None]) ** 2).sum(-1) / h.lengthscale_m**2, h.alpha
            )
        )

    kuu = k(xu, xu) + SGPConfig().jitter * h.outputscale_m2 * np.eye(len(xu))
    kuf, ksu = k(xu, x), k(query, xu)
    sigma = kuu + kuf @ kuf.T / h.noise_m2
    mean_x = h.mean_m + x @ [h.mean_dzdx, h.mean_dzdy]
    mean_q = h.mean_m + query @ [h.mean_dzdx, h.mean_dzdy]
    dense_mean = mean_q + ksu @ np.linalg.solve(sigma, kuf @ (z - mean_x)) / h.noise_m2
    dense_var = (
        h.outputscale_m2
        - np.einsum("qm,mq->q", ksu, np.linalg.solve(kuu, ksu.T))
        + np.einsum("qm,mq->q", ksu, np.linalg.solve(sigma, ksu.T))
    )
    np.testing.assert_allclose(mean, dense_mean, atol=1e-7)
    np.testing.assert_allclose(variance, dense_var, atol=1e-7)


def _unit_kernel(kernel: str, d2: np.ndarray, alpha: float | None) -> np.ndarray:
    r = np.sqrt(d2)
    if kernel == "se":
        return np.exp(-0.5 * d2)
    if kernel == "matern32":
        return (1 + np.sqrt(3) * r) * np.exp(-np.sqrt(3) * r)
    if kernel == "matern52":
        return (1 + np.sqrt(5) * r + 5 * d2 / 3) * np.exp(-np.sqrt(5) * r)
    return (1 + d2 / (2 * alpha)) ** (-alpha)


@pytest.mark.parametrize("kernel", KERNELS)
def test_gradient_is_the_derivative_of_the_mean(kernel: str) -> None:
    model = SGPElevationMap(_config(kernel))
    model.fit(_bumpy_points())
    query = np.random.default_rng(3).uniform(-3.0, 3.0, size=(50, 2))
    _, _, gradient = model.predict(query)
    eps = 1e-5
    for axis in (0, 1):
        step = np.zeros(2)
        step[axis] = eps
        numeric = (model.predict(query + step)[0] - model.predict(query - step)[0]) / (2 * eps)
        np.testing.assert_allclose(gradient[:, axis], numeric, atol=1e-6)


def test_hyperparameters_are_learned_and_warm_started() -> None:
    points = _bumpy_points()
    model = SGPElevationMap(_config("se", iterations=100))  # to convergence
    first = model.fit(points)
    assert 0 < model.fit_info["evaluations"] and not model.fit_info["warm"]
    assert first.lengthscale_m != pytest.approx(1.0, abs=0.02)  # moved from the initial value
    assert first.noise_m2 < 5e-3
    second = model.fit(points + np.array([0.0, 0.0, 0.01]))
    assert model.fit_info["warm"] and model.fit_info["evaluations"] > 0
    # the same surface one centimetre higher: the mean moves, the optimum of the rest does not
    assert second.lengthscale_m == pytest.approx(first.lengthscale_m, rel=0.05)


def test_a_warm_fit_on_points_of_the_same_ground_keeps_its_values_after_one_evaluation() -> None:
    rng = np.random.default_rng(5)

    def ground(n: int) -> np.ndarray:
        xy = rng.uniform(-4.0, 4.0, (n, 2))
        z = 0.3 * np.sin(xy[:, 0]) * np.cos(0.7 * xy[:, 1]) + rng.normal(0.0, 0.02, n)
        return np.column_stack([xy, z])

    model = SGPElevationMap(SGPConfig())
    model.fit(ground(700))
    again = ground(700)  # other points of the same ground: the optimum hardly moves
    warm = model.fit(again)
    assert model.fit_info["warm"] and model.fit_info["evaluations"] == 1
    exact = dataclasses.replace(SGPConfig(), tolerance_change=0.0, tolerance_grad=0.0)
    converged = SGPElevationMap(dataclasses.replace(exact, iterations=200)).fit(again)
    assert model.bound(warm) > model.bound(converged) - SGPConfig().warm_tolerance_change


def test_a_warm_fit_moves_off_a_bound_its_curvature_knew_nothing_of() -> None:
    # a last frame fitted at the noise floor leaves no curvature along the noise: the quasi-Newton
    # step leaves the box by orders of magnitude, and its clipped image rose for every halving
    rng = np.random.default_rng(3)
    xy = rng.uniform(-4.0, 4.0, (600, 2))
    z = 0.3 * np.sin(xy[:, 0]) * np.cos(0.7 * xy[:, 1]) + rng.normal(0.0, 0.01, len(xy))
    data = _FitData.of(xy, z, xy[farthest_point_indices(xy, 100, rng)], "linear")
    cfg = SGPConfig()
    floor = Hyperparameters(1.0, 0.05, 1.0101 * cfg.min_noise_m2, 0.0)

    def per_point(h: Hyperparameters) -> float:
        return _collapsed_bound(data, cfg.kernel, cfg.jitter, _kernel_values(h))[0] / len(z)

    warm = _learn(data, cfg, floor, cfg.warm_iterations, np.diag([0.05, 0.05, 5e4]))[0]
    converged = _learn(data, cfg, floor, 200, None)[0]
    assert per_point(warm) > per_point(converged) - 0.5


def test_same_seed_same_result() -> None:
    points = _bumpy_points(3000)  # above max_points: a seeded subset is used
    cfg = _config("se", max_points=1000)
    a, b = SGPElevationMap(cfg), SGPElevationMap(cfg)
    assert a.fit(points) == b.fit(points)
    np.testing.assert_array_equal(a.predict(points[:20, :2])[0], b.predict(points[:20, :2])[0])


def test_too_few_points_is_a_fit_error() -> None:
    model = SGPElevationMap(_config("se"))
    points = _bumpy_points(30)
    points[15:] = np.nan  # non-finite points are dropped first
    with pytest.raises(FitError, match="only 15 finite points"):
        model.fit(points)
    with pytest.raises(FitError, match="not been fitted"):
        model.predict(np.zeros((1, 2)))


@pytest.mark.parametrize("kernel", KERNELS)
def test_degenerate_clouds_give_finite_maps(kernel: str) -> None:
    rng = np.random.default_rng(4)
    same_xy = np.column_stack([np.full(50, 1.0), np.full(50, 2.0), rng.normal(0, 0.05, 50)])
    on_a_line = np.column_stack([np.linspace(-3, 3, 200), np.zeros(200), np.full(200, -0.6)])
    huge_range = np.column_stack([rng.uniform(-4, 4, (300, 2)), rng.uniform(-50, 50, 300)])
    for points in (same_xy, on_a_line, huge_range):
        model = SGPElevationMap(_config(kernel))
        model.fit(points)
        mean, variance, gradient = model.predict(rng.uniform(-5, 5, (100, 2)))
        assert np.all(np.isfinite(mean)) and np.all(np.isfinite(gradient))
        assert np.all(np.isfinite(variance)) and np.all(variance >= 0.0)


def test_unknown_kernel_is_a_config_error_at_load() -> None:
    from gpnav.config import load_config

    with pytest.raises(ConfigError, match="sgp.kernel: must be one of"):
        load_config(overrides={"sgp": {"kernel": "cubic"}})


def test_model_is_gpytorch_sgpr() -> None:
    model = SGPElevationMap(_config("matern52"))
    model.fit(_bumpy_points())
    assert isinstance(model.gpytorch_model(), SGPRModel)
    assert isinstance(model.gpytorch_model().covar_module, gpytorch.kernels.InducingPointKernel)
    assert isinstance(model.gpytorch_model().scaled.base_kernel, gpytorch.kernels.MaternKernel)


def test_fit_and_prediction_load_no_gpytorch() -> None:
    """GPyTorch is the reference's (``gpytorch_model``): a fresh interpreter that fits and
    predicts does not import it."""
    code = """
import sys
import numpy as np
from gpnav.config import SGPConfig
from gpnav.mapping.sgp import SGPElevationMap
xy = np.random.default_rng(0).uniform(-4.0, 4.0, (300, 2))
model = SGPElevationMap(SGPConfig(inducing_points=30, iterations=5))
model.fit(np.column_stack([xy, 0.1 * np.sin(xy[:, 0])]))
model.predict_all(xy[:10])
print("gpytorch" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"]


@pytest.mark.parametrize("kernel", KERNELS)
def test_closed_form_bound_gradient_equals_autograd(kernel: str) -> None:
    """The bound and its closed-form gradient over the kernel values against autograd through
    GPyTorch's own kernel forward and a plain Cholesky evaluation of the same bound; the mean
    profiled out is the bound's optimum (autograd finds no slope there)."""
    points = _bumpy_points(300)
    x, y = torch.from_numpy(points[:, :2]), torch.from_numpy(points[:, 2])
    u = x[:30].clone()
    cfg = _config(kernel)
    model = SGPRModel(x, y, u, cfg)
    alpha = 1.5 if kernel == "rq" else None
    model.set_hyperparameters(Hyperparameters(0.8, 0.3, 1e-3, 0.05, 0.02, -0.01, alpha))
    h = model.hyperparameters()
    data = _FitData.of(x, y, u, cfg.mean)
    given = _mean_coefficients(h, cfg.mean)
    bound, _, finish = _collapsed_bound(data, kernel, cfg.jitter, _kernel_values(h), given)
    grad = finish()[0]
    base = model.scaled.base_kernel
    modules = [(base, "lengthscale"), (model.scaled, "outputscale"), (model.likelihood, "noise")]
    if kernel == "rq":
        modules.append((base, "alpha"))
    raws = [getattr(m, f"raw_{name}") for m, name in modules]
    reference = model.autograd_bound(x, y, u)
    assert bound == pytest.approx(float(reference.detach()), rel=1e-9)
    by_raw = torch.autograd.grad(reference, raws)
    for (module, name), raw, d_raw, mine in zip(modules, raws, by_raw, grad, strict=True):
        value_by_raw = torch.autograd.grad(getattr(module, name).sum(), raw)[0]
        assert mine == pytest.approx(float(d_raw.sum() / value_by_raw.sum()), rel=1e-6, abs=1e-8)

    best, mean, _ = _collapsed_bound(data, kernel, cfg.jitter, _kernel_values(h))
    assert best > bound
    with torch.no_grad():
        model.mean_module.weights.copy_(torch.from_numpy(mean[1:, None]))
        model.mean_module.bias.fill_(float(mean[0]))
    profiled = model.autograd_bound(x, y, u)
    assert float(profiled.detach()) == pytest.approx(best, rel=1e-9)
    slopes = torch.autograd.grad(profiled, [model.mean_module.weights, model.mean_module.bias])
    assert max(float(s.abs().max()) for s in slopes) < 1e-6 * len(y)


def test_a_warm_start_from_frame_file_values_fits_as_the_uninterrupted_model() -> None:
    points = _bumpy_points()
    later = points + np.array([0.05, -0.03, 0.02])
    model = SGPElevationMap(_config("se"))
    model.fit(points)
    recorded = {**model.hyperparameters.to_dict(), **model.fit_info}  # as a frame file holds them
    assert len(recorded["inverse_hessian"]) == 9
    resumed = SGPElevationMap(_config("se"))
    resumed.warm_start(recorded)
    assert resumed.fit(later) == model.fit(later)
    for curvature in ([1.0, 2.0], [float("nan")] * 9, "not numbers"):  # a damaged file
        damaged = SGPElevationMap(_config("se"))
        damaged.warm_start({**recorded, "inverse_hessian": curvature})
        h = damaged.fit(later)
        assert np.isfinite(h.lengthscale_m) and damaged.fit_info["warm"]


@pytest.mark.parametrize("kernel", KERNELS)
def test_fallback_posterior_is_the_fits_own(kernel: str) -> None:
    """The fallback (``_closed_form``, used where the learned values' factors failed) gives the
    posterior the fit built from its last bound evaluation, at the same values."""
    model = SGPElevationMap(_config(kernel))
    model.fit(_bumpy_points())
    x, y, u = model._data
    fallback = model._closed_form(_FitData.of(x, y, u, model.config.mean), model.hyperparameters)
    for key in ("w", "c"):
        np.testing.assert_allclose(fallback[key], model._posterior[key], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("kernel", ["se", "matern52"])
def test_level_mean_is_the_posterior_about_the_best_constant_mean(kernel: str) -> None:
    points = _bumpy_points()
    points[:, 2] += 0.3 * points[:, 0]  # a plane the learned mean follows
    model = SGPElevationMap(_config(kernel, iterations=2))
    h = model.fit(points)
    query = np.random.default_rng(3).uniform(-12.0, 12.0, size=(300, 2))
    prediction = model.predict_all(query)
    level = float(model._posterior["level"])
    # GPyTorch's own posterior with the plane flattened to that constant
    flat = dataclasses.replace(h, mean_m=level, mean_dzdx=0.0, mean_dzdy=0.0)
    gp = model.gpytorch_model()
    gp.set_hyperparameters(flat)
    gp.eval()
    with torch.no_grad(), gpytorch.settings.sgpr_diagonal_correction(False):
        reference = gp(torch.from_numpy(query)).mean.numpy()
    np.testing.assert_allclose(prediction.level_mean, reference, atol=1e-3)
    # the level is the best constant: the collapsed bound is lower on either side of it
    best = model.bound(flat)
    for step in (-0.05, 0.05):
        assert model.bound(dataclasses.replace(flat, mean_m=level + step)) < best
    # where the points decide the two means agree; far beyond them one returns to the level
    inside = np.abs(query).max(axis=1) < 3.5
    outside = np.abs(query).min(axis=1) > 10.0
    assert np.abs(prediction.level_mean - prediction.mean)[inside].max() < 0.05
    assert np.abs(prediction.level_mean[outside] - level).max() < 0.05
    assert np.abs(prediction.mean[outside] - level).min() > 1.0
    np.testing.assert_array_equal(model.predict(query)[0], prediction.mean)
