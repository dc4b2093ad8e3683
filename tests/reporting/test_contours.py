"""Fig. 2's contour levels come from the terrain's relief."""

from __future__ import annotations

import numpy as np

from gpnav.reporting.figures import contour_levels


def test_flat_ground_with_numerical_noise_lies_inside_one_band() -> None:
    rng = np.random.default_rng(0)
    xs, ys = np.meshgrid(np.linspace(-16, 16, 321), np.linspace(-16, 16, 321))
    hill = 2.1 * np.exp(-(xs**2 + (ys - 5) ** 2) / 8.0)
    z = np.where(hill > 0.01, hill, 0.0) + rng.normal(0.0, 1e-4, xs.shape)  # a mesh's flat ground
    levels = contour_levels(z)
    assert 6 <= len(levels) <= 16  # about ten bands over the 2.1 m relief
    assert np.all(np.diff(levels) > 0) and levels[0] <= z.min() and levels[-1] >= z.max()
    flat = np.abs(hill) <= 0.01
    crossing = [lv for lv in levels if z[flat].min() < lv < z[flat].max()]
    assert crossing == []  # no level line runs through the noise of the ground plane


def test_a_level_terrain_still_gets_increasing_levels() -> None:
    levels = contour_levels(np.full((5, 5), 1.5))
    assert len(levels) >= 2 and np.all(np.diff(levels) > 0)
    assert levels[0] <= 1.5 <= levels[-1]
