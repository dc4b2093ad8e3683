"""Unobserved cells: below the level mean, lowered to the bound, their mean truncated at it."""

from __future__ import annotations

import numpy as np

from gpnav.mapping.fusion import (
    below_level_mean,
    below_sight_lines,
    ground_roughness_m2,
    hidden_variance_scale,
    truncated_mean,
)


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


def test_missed_cells_go_no_higher_than_the_level_mean_nor_below_where_their_ray_landed() -> None:
    elevation = np.linspace(-1.0, 1.0, 12).reshape(3, 4)
    level_mean = np.zeros((3, 4))
    missed = np.ones((3, 4), dtype=bool)
    missed[0] = False  # observed, or beyond the range the points are kept: left alone
    landing = np.full((3, 4), np.nan)
    landing[2, :2] = [0.2, 2.0]  # rays that landed on ground seen just beyond
    result = below_level_mean(elevation, level_mean, missed, landing)
    assert np.array_equal(result[0], elevation[0])
    assert np.array_equal(result[1], np.minimum(elevation[1], 0.0))
    assert result[2, 0] == 0.2  # not below the landing, which lies below the GP's height
    assert result[2, 1] == elevation[2, 1]  # ground seen above the GP's height: kept
    assert np.array_equal(result[2, 2:], np.minimum(elevation[2, 2:], 0.0))
    assert np.array_equal(
        below_level_mean(elevation, level_mean, missed),
        np.where(missed, np.minimum(elevation, 0.0), elevation),
    )


def _ring_scan(heights, rng: np.random.Generator, n: int = 20000) -> np.ndarray:
    """Points out to 12 m, ten times denser within 3 m than beyond, on ``heights(x, y)``."""
    r = np.concatenate([rng.uniform(0.7, 3.0, n), rng.uniform(3.0, 12.0, n // 10)])
    a = rng.uniform(-np.pi, np.pi, len(r))
    x, y = r * np.cos(a), r * np.sin(a)
    return np.stack([x, y, heights(x, y)], axis=1)


def test_ground_roughness_is_the_variance_about_the_plane_of_the_binned_ground() -> None:
    rng = np.random.default_rng(0)
    plane = _ring_scan(lambda x, y: 0.3 * x - 0.1 * y - 0.8, rng)
    assert ground_roughness_m2(plane, 12.0) < 1e-3
    # waves of 0.5 m amplitude (variance 0.125 m^2) on the same plane, 4 m long: binned to
    # 0.5 m cells, the dense near points count as much ground as the sparse far ones
    waves = _ring_scan(lambda x, y: 0.3 * x - 0.1 * y - 0.8 + 0.5 * np.sin(x * np.pi / 2), rng)
    assert 0.10 < ground_roughness_m2(waves, 12.0) < 0.15
    assert ground_roughness_m2(waves[:5], 12.0) is None  # too few cells to say


def test_the_variance_scale_shrinks_the_output_scale_towards_the_roughness() -> None:
    # a fit of few points takes the roughness nearly whole, one of many keeps its own
    few = hidden_variance_scale(0.02, 0.2, points=10, prior_points=150.0)
    many = hidden_variance_scale(0.02, 0.2, points=10_000, prior_points=150.0)
    assert 9.0 < few < 10.0
    assert 1.0 < many < 1.2
    assert hidden_variance_scale(0.2, 0.02, points=10, prior_points=150.0) == 1.0  # smoother
    assert hidden_variance_scale(0.02, None, points=10, prior_points=150.0) == 1.0
    assert hidden_variance_scale(0.02, 0.2, points=10, prior_points=0.0) == 1.0
