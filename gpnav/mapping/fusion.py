"""Per-cell evidence fused with the GP prior, and the standing start's wheel-contact points.

The sparse GP draws a smooth surface through m inducing inputs; what it cannot follow (ridges
finer than its inducing spacing, roughness) it calls noise, sigma_n^2. The height of a cell is
therefore predicted by the GP as N(mu, v + sigma_n^2): the latent variance v of the smooth
surface plus the GP's own noise, which is what a single cell's deviation from that surface is
under the model. A cell holding n points has a second, independent estimate: the mean of its
points, moved to the cell centre along the GP's gradient (the points' centroid is not the
centre), with variance s_c^2 / n, where s_c^2 is the spread of the cell's points about their
mean shrunk towards the frame's pooled spread (a cell of one or two points says little about
its own spread) and never below ``point_sigma_m^2``. The two are combined by their precisions::

    var = 1 / (1 / (v + sigma_n^2) + n / s_c^2)
    mean = var (mu / (v + sigma_n^2) + n zbar / s_c^2)

Where there are many points this is the binned mean, where there are none the GP, whose
variance there gains what extrapolating from the nearest ground seen may add
(``extrapolation_variance``); the variance is the predictive variance of the cell's height in
both.
"""

from __future__ import annotations

import numpy as np

from gpnav.grid import GridGeometry, levelling_rotation

_SHRINK_POINTS = 2.0  # the pooled spread counts as this many points in a cell's spread


def cell_statistics(
    points: np.ndarray, geometry: GridGeometry
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per cell (H x W): point count, mean height, centroid (H x W x 2) and sum of squared
    deviations of the heights of the points (n, 3) inside the grid."""
    pts = np.asarray(points, dtype=np.float64)
    pts = pts[geometry.contains(pts[:, :2])]
    rc = geometry.world_to_cell(pts[:, :2])
    flat = rc[:, 0] * geometry.shape[1] + rc[:, 1]
    size = geometry.shape[0] * geometry.shape[1]
    count = np.bincount(flat, minlength=size).astype(np.float64)
    safe = np.maximum(count, 1.0)
    mean_z = np.bincount(flat, pts[:, 2], minlength=size) / safe
    mean_x = np.bincount(flat, pts[:, 0], minlength=size) / safe
    mean_y = np.bincount(flat, pts[:, 1], minlength=size) / safe
    sq = np.bincount(flat, (pts[:, 2] - mean_z[flat]) ** 2, minlength=size)
    shape = geometry.shape
    centroid = np.stack([mean_x, mean_y], axis=-1).reshape(*shape, 2)
    return count.reshape(shape), mean_z.reshape(shape), centroid, sq.reshape(shape)


def fuse_cells(
    gp_mean_m: np.ndarray,
    gp_variance_m2: np.ndarray,
    gradient: np.ndarray,
    points: np.ndarray,
    geometry: GridGeometry,
    point_sigma_m: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fused elevation (H x W, m), its variance (m^2) and the per-cell point count.

    ``gp_variance_m2`` is the GP's predictive variance of a cell's height (latent + noise);
    ``gradient`` (H x W x 2) the GP mean's gradient, used to move each cell's point mean to the
    cell centre.
    """
    count, mean_z, centroid, sq = cell_statistics(points, geometry)
    xs, ys = geometry.cell_centres()
    offset = np.stack([xs, ys], axis=-1) - centroid
    at_centre = mean_z + np.sum(gradient * offset, axis=-1)
    several = count >= 2
    floor = point_sigma_m**2
    pooled = float(sq[several].sum() / max((count[several] - 1).sum(), 1.0)) if several.any() else 0
    pooled = max(pooled, floor)
    spread = (sq + _SHRINK_POINTS * pooled) / (np.maximum(count - 1.0, 0.0) + _SHRINK_POINTS)
    spread = np.maximum(spread, floor)
    prior_precision = 1.0 / np.maximum(gp_variance_m2, 1e-12)
    data_precision = count / spread
    variance = 1.0 / (prior_precision + data_precision)
    mean = variance * (gp_mean_m * prior_precision + at_centre * data_precision)
    observed = count > 0
    return np.where(observed, mean, gp_mean_m), np.where(observed, variance, gp_variance_m2), count


def contact_points(
    sensor_height_m: float,
    length_m: float,
    width_m: float,
    spacing_m: float,
    roll_rad: float = 0.0,
    pitch_rad: float = 0.0,
) -> np.ndarray:
    """Points (k, 3) of the wheel-contact plane under the footprint, in the levelled frame.

    The plane lies ``sensor_height_m`` below the sensor along the robot's up axis; roll and
    pitch (the levelling of the scan) turn it as they turn the scan.
    """
    nx = max(int(round(length_m / spacing_m)) + 1, 2)
    ny = max(int(round(width_m / spacing_m)) + 1, 2)
    gx, gy = np.meshgrid(
        np.linspace(-length_m / 2, length_m / 2, nx), np.linspace(-width_m / 2, width_m / 2, ny)
    )
    body = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, -sensor_height_m)], axis=1)
    return body @ levelling_rotation(roll_rad, pitch_rad).T


def extrapolation_variance(
    gradient: np.ndarray,
    observed: np.ndarray,
    seen: np.ndarray,
    geometry: GridGeometry,
    factor: float,
) -> np.ndarray:
    """H x W, m^2: what an unobserved cell's height variance lacks where the GP draws it from
    ground known elsewhere. The ground beyond the last cell known may go on at the slope there,
    in any direction; over the distance d to the nearest ``observed`` cell (points or the
    wheel-contact plane) it may rise or fall by |slope| d, so the variance gains
    (``factor`` |slope| d)^2, with the steeper of the slopes at that cell and at the nearest
    cell the scan itself ``seen`` (the ground between the wheels and the first ring may bend as
    steeply as the ring shows). A stationary kernel cannot know this: its output scale is
    learned from the ground the scan saw, and what a scan misses is mostly what lies lower
    (behind crests, in dips), so on rugged ground its 2-sigma band held the truth on half the
    unobserved cells. 0 on observed cells; ``gradient`` is H x W x 2 (dz/dx, dz/dy)."""
    from scipy import ndimage

    slope = np.hypot(gradient[..., 0], gradient[..., 1])
    distance, (rows, cols) = ndimage.distance_transform_edt(~observed, return_indices=True)
    rim_slope = slope[rows, cols]
    if seen.any() and (seen != observed).any():
        rows, cols = ndimage.distance_transform_edt(
            ~seen, return_distances=False, return_indices=True
        )
        rim_slope = np.maximum(rim_slope, slope[rows, cols])
    return (factor * rim_slope * distance * geometry.resolution_m) ** 2


def ground_roughness_m2(
    levelled_points: np.ndarray, range_m: float, min_range_m: float = 0.0, cell_m: float = 0.5
) -> float | None:
    """m^2: the variance about their best plane of the mean heights of the ``cell_m`` cells
    that hold a return within ``range_m`` (horizontal, sensor-centred, beyond ``min_range_m``)
    of ``levelled_points`` (n, 3); binned so dense near rings weigh as much ground as far
    ones. None with fewer than 10 cells."""
    pts = np.asarray(levelled_points, dtype=np.float64)
    r = np.hypot(pts[:, 0], pts[:, 1])
    side = int(np.ceil(2.0 * range_m / cell_m)) + 1  # cell edges at -range_m + k cell_m
    corner = cell_m / 2 - range_m
    geometry = GridGeometry((side, side), (corner, corner), cell_m)
    count, mean_z, centroid, _ = cell_statistics(pts[(r <= range_m) & (r > min_range_m)], geometry)
    held = count > 0
    if held.sum() < 10:
        return None
    z = mean_z[held]
    design = np.column_stack([centroid[held], np.ones_like(z)])
    coef = np.linalg.lstsq(design, z, rcond=None)[0]
    return float(np.mean((z - design @ coef) ** 2))


def hidden_variance_scale(
    outputscale_m2: float, roughness_m2: float | None, points: int, prior_points: float
) -> float:
    """The factor (>= 1) on the variance of the cells a scan missed: the fitted output scale
    shrunk towards the scan's ``roughness_m2`` (``ground_roughness_m2``), as a prior worth
    ``prior_points`` against the fit's ``points``, over the fitted one. A scan that saw little
    ground near the robot (on a knob, the ground falls away below every beam) learns its
    output scale from a handful of points and calls what it missed certain; one that saw much
    keeps its own. Only a rougher scan raises the variance."""
    if roughness_m2 is None or prior_points <= 0 or outputscale_m2 <= 0:
        return 1.0
    ratio = max(1.0, roughness_m2 / outputscale_m2)
    return (points + prior_points * ratio) / (points + prior_points)


def below_level_mean(
    elevation_m: np.ndarray,
    level_mean_m: np.ndarray,
    missed: np.ndarray,
    landing_m: np.ndarray | None = None,
) -> np.ndarray:
    """H x W, m: the heights of the cells the scan ``missed`` no higher than the GP's posterior
    mean about a constant mean (``level_mean_m``, ``gpnav.mapping.sgp.Prediction``).

    Far from its points the GP returns to its mean function; the learned plane carries the
    rise of the ground the scan saw on into the ground it missed, while ground that rose there
    would mostly have been seen: what a scan misses lies lower. Where the points decide, the
    two posteriors agree. A cell is not taken below the ground its bounding ray landed on
    (``landing_m``, H x W, NaN where no ray passed over it) where that lies lower than the GP's
    height: up a slope between two rings that is the next ring's ground, and the cell is a gap
    between ground seen on both sides.
    """
    expected = np.where(missed, np.minimum(elevation_m, level_mean_m), elevation_m)
    if landing_m is not None:
        with np.errstate(invalid="ignore"):
            floor = np.where(np.isfinite(landing_m), np.minimum(elevation_m, landing_m), -np.inf)
        expected = np.maximum(expected, floor)
    return expected


def below_sight_lines(
    elevation_m: np.ndarray,
    bound_m: np.ndarray,
    unobserved: np.ndarray,
    ceiling_m: np.ndarray | None = None,
) -> np.ndarray:
    """H x W, m: the elevation with its ``unobserved`` cells lowered to what the scan's rays say.

    Under a sight line (``bound_m`` finite) the ground cannot stand above the ray that passed
    over it: the GP's height is lowered to the bound. Where no ray passed over a cell,
    ``ceiling_m`` (when given) is the top of what stopped every ray of its direction, and the
    height is lowered to that: nothing bounds such ground, but the GP's mean plane would carry
    the rise of a face the scan saw on beyond it without limit (ground that does rise on hides
    behind a face steeper than the highest beam). Without a ceiling this is the likeliest
    surface under the sight lines, the mode of each cell's height below its bound: the surface
    the traversability features are computed on (``gpnav.mapping.pipeline``). The ceiling is a
    belief, not a bound, and goes into the expected heights (the elevation layer) only: on a
    slope steeper than the highest beam it would stand a false step in the robot's way.
    """
    limit = bound_m if ceiling_m is None else np.where(np.isnan(bound_m), ceiling_m, bound_m)
    with np.errstate(invalid="ignore"):
        under = unobserved & (elevation_m > limit)
    return np.where(under, limit, elevation_m)


def truncated_mean(
    lowered_m: np.ndarray,
    variance_m2: np.ndarray,
    bound_m: np.ndarray,
    missed: np.ndarray,
    max_sigma_m: float,
) -> np.ndarray:
    """H x W, m: the expected height of each cell the scan ``missed`` (no return there) under a
    sight line, given that its ground lies below the bound U.

    A cell's height is N(mu, s^2), mu the height ``below_sight_lines`` lowered to U; below U its
    mean is mu - s phi(a) / Phi(a), a = (U - mu) / s. What a scan misses is what lies lower: on
    ridged and DEM-like scans the errors of mu on these cells, in units of the map's sigma, have
    the truncated normal's mean and spread (benchmarks/RESULTS.md). s is the map's sigma but at
    most ``max_sigma_m``: the extrapolation term of the variance grows with distance without
    limit, the ground does not. Other cells keep ``lowered_m``. The variance is left as it is,
    a conservative band (the truncated one is narrower).
    """
    from scipy.special import ndtr

    expected = np.array(lowered_m, dtype=np.float64)
    cells = missed & np.isfinite(bound_m)
    sigma = np.maximum(np.minimum(np.sqrt(variance_m2[cells]), max_sigma_m), 1e-9)
    a = (bound_m[cells] - expected[cells]) / sigma  # >= 0, so Phi(a) >= 1/2
    expected[cells] -= sigma * np.exp(-0.5 * a * a) / (np.sqrt(2.0 * np.pi) * ndtr(a))
    return expected
