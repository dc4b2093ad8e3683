"""Negative obstacles: drops the LiDAR cannot see into (pits, ditches, cliff edges, far sides).

A LiDAR's first return says the ray met nothing before it: the ground under every cell the ray
passed over lies *below* the ray there. So each cell gets an upper bound on its ground height,

    U(c) = r_c * min over rays of its azimuth sector reaching beyond r_c of (z_hit / r_hit),

from the returns (z_hit, r_hit: levelled height and horizontal range of the hit) and from the
beams that returned nothing, downward or upward (they went at least ``no_return_range_m``
without meeting ground: a virtual hit there, along the beam; an upward one bounds the ground
beyond a crest that stands above the sensor). The bound is what a far wall seen lower than the
near rim, a return from below the surface, or a missing ground return all say. A cell that holds
no point, and whose bound lies more than ``robot.step_crit_m`` below the ground seen nearest to
it, is a drop the robot cannot see the bottom of: a negative obstacle, never traversable. So is one
whose bounding ray came down more than that below the ground seen nearest (``_drop_shadow``:
the ray went over an edge), and a hole no beam reached, with the margin its gap may hide.
Elsewhere an unobserved cell's height is taken below the bound (the ground cannot stand above
a ray that passed over it): ``gpnav.mapping.fusion.below_sight_lines``.

From 3-5 m a pit 2 m across shows little: its far wall a few decimetres below the rim, the rest
unseen; closer, the strip behind its rim falls into the blind disc. A trial therefore looks
again every ``TrialConfig.rescan_distance_m`` of driving, so that every stretch of ground ahead
passes through the mapped ring (beyond the blind disc, within range) of some scan. What no
scan mapped stays unknown: inside the blind disc, ground that no remembered scan saw is unseen
(``unseen_ground``), never flat.

Missing beams are found from the ring pattern of ``LidarConfig`` (beams spread evenly over the
vertical field of view): each return's ring follows from its elevation angle in the sensor
frame. When the returns do not match that pattern (another sensor), missing beams are not used.
"""

from __future__ import annotations

import numpy as np

from gpnav.config import LidarConfig
from gpnav.grid import GridGeometry

SECTORS = 720  # azimuth sectors of the bound (0.5 deg)
_RING_TOLERANCE_RAD = np.deg2rad(0.25)
_RING_MATCH_SHARE = 0.9  # share of returns on the ring pattern needed to trust missing beams
_NO_RETURN_AZIMUTHS = 180  # azimuth bins in which a beam counts as missing (2 deg)
_NEAR_FACTOR = 2.5  # returns within this many minimum ranges: something may hide inside it
_HOLE_GROWTH_M = 1.0  # the most a hole grows towards the ground seen (negative_obstacles)


def missing_beam_directions(sensor_points: np.ndarray, lidar: LidarConfig) -> np.ndarray:
    """Unit directions (k, 3), sensor frame, of (ring, 2-deg azimuth) bins with no return, one
    for each bound sector (``SECTORS``) of the bin; empty when the returns do not follow the ring
    pattern of ``lidar``."""
    pts = np.asarray(sensor_points, dtype=np.float64)
    if len(pts) == 0 or lidar.beams < 2:
        return np.empty((0, 3))
    half = np.deg2rad(lidar.vertical_fov_deg) / 2
    spacing = 2 * half / (lidar.beams - 1)
    x, y, z = pts.T
    horizontal_sq = x * x + y * y
    elevation = np.arctan2(z, np.sqrt(horizontal_sq))
    ring_f = (elevation + half) / spacing
    ring = np.rint(ring_f).astype(np.int64)
    on_pattern = (np.abs(ring_f - ring) * spacing <= _RING_TOLERANCE_RAD) & (ring >= 0)
    on_pattern &= ring < lidar.beams
    if on_pattern.mean() < _RING_MATCH_SHARE:
        return np.empty((0, 3))
    azimuth = np.arctan2(y, x)
    abin = ((azimuth + np.pi) / (2 * np.pi) * _NO_RETURN_AZIMUTHS).astype(np.int64)
    abin = np.clip(abin, 0, _NO_RETURN_AZIMUTHS - 1)
    seen = np.zeros((lidar.beams, _NO_RETURN_AZIMUTHS), dtype=bool)
    seen[ring[on_pattern], abin[on_pattern]] = True
    # A beam that met something inside the sensor's minimum range returns nothing either: where
    # any return of an azimuth (or its neighbours) lies that close, its missing beams say nothing.
    close = np.zeros(_NO_RETURN_AZIMUTHS, dtype=bool)
    close[abin[horizontal_sq + z * z < (_NEAR_FACTOR * lidar.min_range_m) ** 2]] = True
    close = close | np.roll(close, 1) | np.roll(close, -1)
    # only runs of three empty bins (6 deg) count: sparse azimuth sampling and single drop-outs
    # leave isolated gaps, a drop leaves a run
    empty = ~seen
    run = empty & np.roll(empty, 1, axis=1) & np.roll(empty, -1, axis=1)
    rings, bins = np.nonzero(run & ~close[None, :])
    # one direction per bound sector of the bin: a bin spans several sectors, and a sector
    # without its own ray would have no bound (NaN) over a pit that swallowed the beam
    per_bin = max(SECTORS // _NO_RETURN_AZIMUTHS, 1)
    rings = np.repeat(rings, per_bin)
    offsets = np.tile((np.arange(per_bin) + 0.5) / per_bin, len(bins))
    el = -half + rings * spacing
    az = -np.pi + (np.repeat(bins, per_bin) + offsets) * (2 * np.pi / _NO_RETURN_AZIMUTHS)
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=1)


def sight_lines(
    levelled_points: np.ndarray,
    geometry: GridGeometry,
    missing_directions: np.ndarray | None = None,
    no_return_range_m: float = 5.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """U (H x W, m): the highest the ground under each cell can be given the rays that passed
    over it, and the levelled height (H x W, m) at which the ray that sets U ended: its return,
    or its virtual hit for a missing beam (both NaN where no ray passed over). A ray that passed
    over a cell and came down far below the ground seen next to it went over a drop: what lies
    under the cell is unseen. Third, where no ray passed over a cell (every ray of its
    direction met something in front of it), the height (H x W, m) of the highest of those
    returns: the top of what hides the cell (NaN elsewhere).

    ``levelled_points`` (n, 3) are every return of the scan, levelled and sensor-centred;
    ``missing_directions`` (k, 3) the levelled directions of beams without a return, downward
    (into a pit) or upward (over a crest: ground beyond it stands below that beam too).
    """
    pts = np.asarray(levelled_points, dtype=np.float64)
    returns = len(pts)
    if missing_directions is not None and len(missing_directions):
        d = np.asarray(missing_directions, dtype=np.float64)
        horizontal = np.hypot(d[:, 0], d[:, 1])
        d = d[horizontal > 1e-6]
        up = d[:, 2] >= 0
        if up.any():  # of a sector's upward beams only the lowest can set a bound
            u = d[up]
            u_sector = _sector(u[:, 0], u[:, 1])
            order = np.lexsort((u[:, 2], u_sector))
            first = np.unique(u_sector[order], return_index=True)[1]
            d = np.concatenate([d[~up], u[order[first]]])
        virtual = d * (no_return_range_m / np.hypot(d[:, 0], d[:, 1]))[:, None]
        pts = np.concatenate([pts, virtual])
    r = np.hypot(pts[:, 0], pts[:, 1])
    off_axis = r > 1e-3
    real = (np.arange(len(pts)) < returns)[off_axis]  # returns, not virtual hits
    pts, r = pts[off_axis], r[off_axis]
    bound = np.full(geometry.shape, np.nan)
    if len(pts) == 0:
        return bound, bound.copy(), bound.copy()
    sector = _sector(pts[:, 0], pts[:, 1])
    tangent = pts[:, 2] / r
    # Sorted by sector, then by range from far to near, a running minimum of the tangent gives,
    # at each point, the lowest ray of its sector reaching at least as far. The sector offset
    # keeps the running minimum from leaking across sectors; the ray's end height rides along
    # as the imaginary part (NumPy orders complex numbers by their real part first).
    r_top = float(r.max()) + 1.0
    keys = sector * r_top + (r_top - r)  # by sector, then from far to near
    order = np.argsort(keys, kind="stable")
    sector, keys, tangent, real = sector[order], keys[order], tangent[order], real[order]
    z = pts[order, 2]
    spread = float(tangent.max() - tangent.min()) + 1.0
    running_key = np.minimum.accumulate((tangent - sector * spread) + 1j * z)
    running = running_key.real + sector * spread
    xs, ys = geometry.cell_centres()
    rc = np.hypot(xs, ys)
    sc = _sector(xs, ys)
    # the last point of the cell's sector whose range exceeds the cell's
    idx = np.searchsorted(keys, sc * r_top + (r_top - rc), side="left") - 1
    ok = idx >= 0
    idx_safe = np.maximum(idx, 0)
    ok &= sector[idx_safe] == sc
    top = np.full(SECTORS, -np.inf)  # the highest return of each sector
    starts = np.flatnonzero(np.r_[True, sector[1:] != sector[:-1]])
    top[sector[starts]] = np.maximum.reduceat(np.where(real, z, -np.inf), starts)
    ceiling = np.where(~ok & np.isfinite(top[sc]), top[sc], np.nan)
    return (
        np.where(ok, rc * running[idx_safe], np.nan),
        np.where(ok, running_key.imag[idx_safe], np.nan),
        ceiling,
    )


def _sector(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    s = ((np.arctan2(y, x) + np.pi) / (2 * np.pi) * SECTORS).astype(np.int64)
    return np.clip(s, 0, SECTORS - 1)


def negative_obstacles(
    elevation_m: np.ndarray,
    observed: np.ndarray,
    bound_m: np.ndarray,
    geometry: GridGeometry,
    step_crit_m: float,
    lidar: LidarConfig,
    max_range_m: float,
    tilt_rad: float = 0.0,
    landing_m: np.ndarray | None = None,
) -> np.ndarray:
    """H x W bool: the unobserved cells that hide a drop.

    - *below the rim*: the sight-line bound lies more than ``step_crit_m`` below the elevation
      of the nearest observed cell;
    - *unseen holes*: beyond the blind disc (the lowest beam, tilted by ``tilt_rad``, meets
      ground h below the sensor at h / tan(fov / 2 - tilt), h from the map's elevation) and
      within ``max_range_m``, cells farther from every observed cell than the gap between two
      rings on flat ground there (r^2 dtheta / h, plus a cell): ground there would have been hit
      by some beam, so what lies there is lower than the sensor could see; and the unobserved
      cells within that gap of them (at most ``_HOLE_GROWTH_M``), which the same gap may hide;
    - with ``landing_m`` (``sight_lines``), *drop shadows* (``_drop_shadow``).
    """
    from scipy import ndimage

    if not observed.any():
        return np.zeros(observed.shape, dtype=bool)
    distance, (rows, cols) = ndimage.distance_transform_edt(~observed, return_indices=True)
    nearest = elevation_m[rows, cols]
    with np.errstate(invalid="ignore"):
        below_rim = np.isfinite(bound_m) & (nearest - bound_m > step_crit_m)
    # h from the map's elevation: a hole it does not know of keeps the surface it was drawn
    # over, so a pit does not widen the blind disc
    r, h, blind = _blind_disc(elevation_m, geometry, lidar, tilt_rad)
    spacing = np.deg2rad(lidar.vertical_fov_deg) / max(lidar.beams - 1, 1)
    gap = 2.0 * 0.5 * r * r * spacing / h + geometry.resolution_m
    holes = (r >= blind) & (r <= max_range_m) & (distance * geometry.resolution_m > gap)
    if holes.any():
        # measured, one scan (tests): 1.0 m flags the whole of pits 2-5 m deep 2.8-3.5 m away
        # (0.8 m: a cliff cell stays reachable) and 4.6 % of rough drivable ground within
        # 4.5 m (the whole gap: 6.5 %)
        to_hole = ndimage.distance_transform_edt(~holes) * geometry.resolution_m
        holes |= (to_hole <= np.minimum(gap, _HOLE_GROWTH_M)) & (r <= max_range_m)
    drops = below_rim | holes
    if landing_m is not None:
        drops |= _drop_shadow(nearest, landing_m, geometry, step_crit_m, lidar, tilt_rad)
    return ~observed & drops


def unseen_ground(
    elevation_m: np.ndarray,
    observed: np.ndarray,
    geometry: GridGeometry,
    lidar: LidarConfig,
    roll_rad: float,
    pitch_rad: float,
    gap_m: float,
    viewed: np.ndarray | None = None,
) -> np.ndarray:
    """H x W bool: the cells of the blind disc that no observed cell lies within ``gap_m`` of
    (of them, with ``viewed``, those an earlier scan's beams would have reached: ground a
    robot that never left its first blind disc could not have seen is not suspect), and the
    unobserved cells within ``gap_m`` of them (the margin the gap may hide).

    The blind disc is taken along each direction: the lowest beam, in the sensor's ring plane
    tilted by ``roll_rad`` and ``pitch_rad``, meets ground h below the sensor (h over the observed
    ground nearest) at h / tan(fov / 2 - e(phi)), where e(phi) is the ring plane's elevation along
    azimuth phi (nose-up pitch widens it ahead, narrows it behind). No beam of the scan reaches
    the ground inside it, so only the points remembered from earlier scans say what it is; where
    they say nothing (a ditch or a pit's near half that no scan saw, the ground ahead of a robot
    pitched nose-up) the ground is unseen, not flat.
    """
    from scipy import ndimage

    if not observed.any():
        return np.zeros(observed.shape, dtype=bool)
    xs, ys = geometry.cell_centres()
    phi = np.arctan2(ys, xs)
    # the sensor's up axis in the levelled frame (ROS roll, pitch: R = Ry(pitch) Rx(roll))
    nx = np.cos(roll_rad) * np.sin(pitch_rad)
    ny = -np.sin(roll_rad)
    nz = np.cos(roll_rad) * np.cos(pitch_rad)
    ring_elevation = np.arctan2(-(nx * np.cos(phi) + ny * np.sin(phi)), nz)
    distance, (rows, cols) = ndimage.distance_transform_edt(~observed, return_indices=True)
    distance = distance * geometry.resolution_m
    # h over the ground seen nearest: a ditch's unseen floor must not widen the disc
    nearest = np.asarray(elevation_m, dtype=np.float64)[rows, cols]
    r, _, blind = _blind_disc(nearest, geometry, lidar, ring_elevation)
    unseen = (r < blind) & (distance > gap_m)
    if viewed is not None:
        unseen &= viewed
    if unseen.any():
        to_unseen = ndimage.distance_transform_edt(~unseen) * geometry.resolution_m
        unseen |= ~observed & (to_unseen <= gap_m)
    return unseen


def _blind_disc(
    elevation_m: np.ndarray,
    geometry: GridGeometry,
    lidar: LidarConfig,
    tilt_rad: float | np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cell (H x W): range from the sensor, the sensor's height h above the ground
    ``elevation_m`` and the radius of the blind disc there: the lowest beam, tilted up by
    ``tilt_rad`` (one angle, or one per cell), meets ground h below the sensor at
    h / tan(fov / 2 - tilt), plus a cell."""
    xs, ys = geometry.cell_centres()
    h = np.maximum(-np.asarray(elevation_m, dtype=np.float64), 0.1)
    half_fov = np.deg2rad(lidar.vertical_fov_deg) / 2
    blind = h / np.tan(np.maximum(half_fov - tilt_rad, 0.05)) + geometry.resolution_m
    return np.hypot(xs, ys), h, blind


def _drop_shadow(
    nearest_m: np.ndarray,
    landing_m: np.ndarray,
    geometry: GridGeometry,
    step_crit_m: float,
    lidar: LidarConfig,
    tilt_rad: float,
) -> np.ndarray:
    """H x W bool: the cells beyond the blind disc in the shadow of a drop (of them, the
    unobserved ones are drops), given the elevation of the observed cell nearest each cell.

    The ray that bounds such a cell (``sight_lines``) ended more than ``step_crit_m`` below the
    ground observed nearest to the cell: it went over an edge (a pit's rim, a crest, a cliff)
    and what lies under the cell may be far lower. The strip just behind a rim lies too close
    under the grazing ray for the bound alone to call it a drop; where the ray came down says
    it. The blind disc is left out: the lowest beam passes over all of it, so one drop beyond
    would shadow the whole disc, which the memory of earlier scans covers instead. It is taken
    over the ground seen nearest: a pit's unseen floor must not widen it.
    """
    r, _, blind = _blind_disc(nearest_m, geometry, lidar, tilt_rad)
    with np.errstate(invalid="ignore"):
        below = nearest_m - landing_m > step_crit_m
    return below & (r >= blind)
