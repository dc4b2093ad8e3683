"""Unobserved cells: lowered to the bound, truncated at it, drawn toward the seen level."""

from __future__ import annotations

import numpy as np

from gpnav.mapping.fusion import below_sight_lines, toward_seen_level, truncated_mean


def _cells() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rows of cells: mean -1 m, sigma 0.1-1.5 m, bounds from 1 m below to 1 m above, none."""
    sigma = np.linspace(0.1, 1.5, 8)
    elevation = np.full((6, 8), -1.0)
    variance = np.broadcast_to(sigma**2, (6, 8)).copy()
    bound = np.broadcast_to(np.array([-2.0, -1.5, -1.0, -0.5, 0.0, np.nan])[:, None], (6, 8))
    unobserved = np.ones((6, 8), dtype=bool)
    return elevation, variance, bound.copy(), unobserved


def test_cells_are_lowered_to_their_bound_or_the_ceiling_and_the_rest_kept() -> None:
    elevation, _, bound, unobserved = _cells()
    unobserved[:, 0] = False  # observed cells keep their heights, whatever the bound says
    ceiling = np.full_like(bound, np.nan)
    ceiling[5, :] = -1.2  # no ray passed over the last row: the top of what stopped them
    surface = below_sight_lines(elevation, bound, unobserved, ceiling)
    limit = np.where(np.isnan(bound), ceiling, bound)
    assert np.array_equal(surface[:, 1:], np.minimum(elevation, limit)[:, 1:])
    assert np.array_equal(surface[:, 0], elevation[:, 0])
    no_ceiling = below_sight_lines(elevation, bound, unobserved)
    assert np.array_equal(no_ceiling[5], elevation[5])


def test_the_truncated_mean_is_the_mean_of_the_heights_below_the_bound() -> None:
    elevation, variance, bound, unobserved = _cells()
    surface = below_sight_lines(elevation, bound, unobserved)
    result = truncated_mean(surface, variance, bound, unobserved, max_sigma_m=10.0)
    rng = np.random.default_rng(0)
    for r, c in [(0, 3), (1, 0), (2, 7), (3, 5), (4, 2)]:
        draws = rng.normal(surface[r, c], np.sqrt(variance[r, c]), 400_000)
        below = draws[draws <= bound[r, c]]
        assert abs(result[r, c] - below.mean()) < 5e-3 * np.sqrt(variance[r, c])
    known = np.isfinite(bound)
    assert np.all(result[known] <= surface[known])
    assert np.all(result[:3] < surface[:3])  # bounds at or below the GP's height: a = 0
    assert np.array_equal(result[~known], surface[~known])


def test_only_missed_cells_move_and_the_cap_limits_the_shift() -> None:
    elevation, variance, bound, unobserved = _cells()
    surface = below_sight_lines(elevation, bound, unobserved)
    missed = unobserved.copy()
    missed[:, 1] = False  # beyond the points' range: lowered to the bound, no more
    capped = truncated_mean(surface, variance, bound, missed, max_sigma_m=0.3)
    free = truncated_mean(surface, variance, bound, missed, max_sigma_m=10.0)
    assert np.array_equal(capped[:, 1], surface[:, 1])
    known = np.isfinite(bound)
    # at a = 0 the shift is sigma sqrt(2 / pi), and a >= 0 on a lowered height
    assert np.all(surface[known] - capped[known] <= 0.3 * np.sqrt(2 / np.pi) + 1e-12)
    assert np.all(capped[known] >= free[known] - 1e-12)


def test_unobserved_heights_fall_toward_the_seen_level_with_distance_and_never_rise() -> None:
    # a plane rising 0.5 m per m from x = 0 (observed up to column 4, 0.2 m cells), level 0 m
    resolution_m, lengthscale_m = 0.2, 0.6
    x = np.arange(30) * resolution_m
    elevation = np.broadcast_to(0.5 * x - 1.0, (5, 30)).copy()
    observed = np.zeros(elevation.shape, dtype=bool)
    observed[:, :5] = True
    result = toward_seen_level(elevation, ~observed, observed, 0.0, lengthscale_m, resolution_m)
    assert np.array_equal(result[:, :5], elevation[:, :5])
    d = (np.arange(30) - 4).clip(0) * resolution_m
    rho = np.exp(-0.5 * (d / lengthscale_m) ** 2)
    expected = np.minimum(elevation[0], (elevation[0] - 0.0) * rho)
    assert np.allclose(result[0], expected)
    assert np.all(result <= elevation)
    far = d > 3 * lengthscale_m
    assert np.all(np.abs(result[0, far]) < 0.05)  # the level, where the kernel forgot the rim
    # a plane that falls away below the level keeps its heights: ground the scan missed is lower
    falling = -elevation
    kept = toward_seen_level(falling, ~observed, observed, 0.0, lengthscale_m, resolution_m)
    assert np.array_equal(kept[:, 5:][falling[:, 5:] < 0], falling[:, 5:][falling[:, 5:] < 0])
