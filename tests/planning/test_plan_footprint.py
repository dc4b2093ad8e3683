"""The per-map footprint tables against a direct count of every window."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.grid import GridGeometry
from gpnav.planning.footprint import FootprintGrid, blocked_count_image, border_crossing_mask


@pytest.mark.parametrize("k", [1, 2, 3, 4, 5])
def test_blocked_count_matches_direct_window_sums(k: int) -> None:
    blocked = np.random.default_rng(k).random((9, 11)) > 0.6
    lo = k // 2
    direct = np.array(
        [
            [
                blocked[
                    max(r - lo, 0) : max(r - lo + k, 0), max(c - lo, 0) : max(c - lo + k, 0)
                ].sum()
                for c in range(11)
            ]
            for r in range(9)
        ]
    )
    np.testing.assert_array_equal(blocked_count_image(blocked, k), direct)


def test_border_mask_marks_windows_leaving_the_map() -> None:
    mask = border_crossing_mask((6, 7), 3)
    assert mask[0].all() and mask[-1].all() and mask[:, 0].all() and mask[:, -1].all()
    assert not mask[1:-1, 1:-1].any()
    assert not border_crossing_mask((6, 7), 1).any()


def test_nan_traversability_is_blocked_and_start_window_is_cleared() -> None:
    g = GridGeometry.centred(2.0, 2.0, 0.2)
    tau = np.zeros(g.shape)
    tau[4:7, 4:7] = 1.0  # under the robot at (0, 0): cells 4..5 hold the centre
    tau[0, 9] = np.nan
    elev = np.zeros(g.shape)
    plain = FootprintGrid.build(g, tau, elev, 0.3, 3)
    cleared = FootprintGrid.build(g, tau, elev, 0.3, 3, free_xy=(0.0, 0.0))
    rc = g.world_to_cell(np.array([0.0, 0.0]))
    assert not plain.free_mask()[rc[0], rc[1]]
    assert cleared.free_mask()[rc[0], rc[1]]
    assert not plain.free_mask()[1, 9]  # the NaN cell blocks its neighbours' windows
