"""Figure functions of the report, each drawing into a matplotlib ``ax`` it is given.

Fig. 2 style: ``draw_environment_paths`` (contour map of an environment with trial paths).
Fig. 4 style: ``draw_velocity`` (a few trials), ``draw_velocity_band`` (many: the median and
interquartile band over light traces). Fig. 5 style: ``draw_attitude`` (roll or pitch with the
robot's limit). Stage times: ``draw_stage_times``. Fig. 3's panel (a): ``draw_terrain_window``
(the ground truth under the local map). Figures are ``matplotlib.figure.Figure`` objects, never
pyplot, so the Agg canvas renders them without a display and no global state is touched.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from matplotlib.ticker import ScalarFormatter

from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.simulation.terrain import Terrain

FAILED_COLOUR = "#d62728"
TRACE_COLOUR = "#8c8c8c"
START_COLOUR = "#2ca02c"
GOAL_COLOUR = "#ff7f0e"
METHOD_COLOURS = ("#1f4e9c", "#7b3294", "#008080", "#8c564b", "#e377c2", "#17becf")


@dataclass
class TrialSeries:
    """One trial's recorded trajectory, labelled for plotting."""

    label: str  # method / localisation, for legends
    trial: int
    success: bool
    end_reason: str
    arrays: dict[str, np.ndarray]  # t (s), x, y (m), roll, pitch (rad), v (m/s) ...

    def get(self, name: str) -> np.ndarray:
        return np.asarray(self.arrays[name], dtype=float)


def label_colours(labels: list[str]) -> dict[str, str]:
    """A fixed colour per label (method), in first-seen order."""
    out: dict[str, str] = {}
    for lab in labels:
        if lab not in out:
            out[lab] = METHOD_COLOURS[len(out) % len(METHOD_COLOURS)]
    return out


def terrain_window(
    terrain: Terrain, bounds_xy: tuple[float, float, float, float], cell_m: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X, Y, Z (m) of the terrain sampled on a regular grid over ``bounds_xy`` (xmin, xmax, ymin,
    ymax), at most ``cell_m`` apart."""
    xmin, xmax, ymin, ymax = bounds_xy
    nx = max(2, int(np.ceil((xmax - xmin) / cell_m)) + 1)
    ny = max(2, int(np.ceil((ymax - ymin) / cell_m)) + 1)
    xs, ys = np.meshgrid(np.linspace(xmin, xmax, nx), np.linspace(ymin, ymax, ny))
    return xs, ys, terrain.height(xs, ys)


def contour_levels(heights_m: np.ndarray, target_bands: int = 10) -> np.ndarray:
    """Contour levels chosen from the terrain's relief, not from its raw extremes.

    The step is the "nice" value (1, 2, 2.5 or 5 x 10^k m) nearest to the relief (the 0.5-99.5
    percentile range, so a few stray vertices do not set it) over ``target_bands``; the levels sit
    half a step off the median height, so that wide flat ground (a mesh's ground plane with
    numerical noise, the median of such a scene) lies inside one band instead of on a level line,
    where the noise would draw thousands of hairline contours. They span the whole range.
    """
    z = np.asarray(heights_m, dtype=float)
    z = z[np.isfinite(z)]
    if z.size == 0:
        return np.array([0.0, 1.0])
    lo, hi = np.percentile(z, [0.5, 99.5])
    relief = max(float(hi - lo), 1e-3)
    raw = relief / target_bands
    exponent = 10.0 ** np.floor(np.log10(raw))
    nice = np.array([1.0, 2.0, 2.5, 5.0, 10.0]) * exponent
    step = float(nice[np.argmin(np.abs(np.log(nice / raw)))])
    base = float(np.median(z)) + step / 2
    k_lo = np.floor((float(z.min()) - base) / step)
    k_hi = np.ceil((float(z.max()) - base) / step)
    return base + np.arange(k_lo, k_hi + 1) * step


def draw_environment_paths(
    ax: Any,
    terrain: Terrain | None,
    series: list[TrialSeries],
    tasks: list[tuple[str, tuple[float, float], tuple[float, float]]] = (),
    title: str = "",
) -> None:
    """Topographic map (filled contours at ``contour_levels``, elevation colour bar) of the whole
    terrain with every trial's (x, y) path.

    Successful trials are solid lines in their method's colour; failed ones dashed red, ending in a
    cross. Each task in ``tasks`` (name, start, goal) gets a green start circle and an orange goal
    star, labelled with its name. Without a terrain only the paths are drawn.
    """
    colours = label_colours([s.label for s in series])
    if terrain is not None:
        xs, ys, zs = terrain_window(terrain, terrain.bounds_xy, cell_m=0.15)
        levels = contour_levels(zs)
        filled = ax.contourf(xs, ys, zs, levels=levels, cmap="gist_earth", alpha=0.9)
        ax.contour(xs, ys, zs, levels=levels, colors="k", linewidths=0.3, alpha=0.5)
        ax.figure.colorbar(filled, ax=ax, label="elevation (m)", shrink=0.85)
    seen: set[str] = set()
    for s in series:
        x, y = s.get("x"), s.get("y")
        if s.success:
            name = s.label if s.label not in seen else None
            seen.add(s.label)
            ax.plot(x, y, "-", color=colours[s.label], lw=1.2, alpha=0.85, label=name)
        else:
            name = "failed" if "failed" not in seen else None
            seen.add("failed")
            ax.plot(x, y, "--", color=FAILED_COLOUR, lw=1.2, alpha=0.9, label=name)
            ax.plot(x[-1:], y[-1:], "x", color=FAILED_COLOUR, ms=7, mew=2)
    for i, (name, start, goal) in enumerate(tasks):
        for xy, marker, colour, size, tag in (
            (start, "o", START_COLOUR, 9, "start"),
            (goal, "*", GOAL_COLOUR, 14, "goal"),
        ):
            ax.plot(
                *xy, marker, color=colour, mec="k", ms=size, zorder=5, label=tag if i == 0 else None
            )
        for xy, tag in ((start, "start"), (goal, "goal")):
            ax.annotate(
                f"{name} {tag}", xy, xytext=(5, 5), textcoords="offset points", fontsize=7, zorder=6
            )
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.legend(loc="best", fontsize=7, framealpha=0.85)


def _plot_over_time(
    ax: Any, series: list[TrialSeries], key: str, lw: float, alpha: float, grey: bool = False
) -> bool:
    """``key`` over time of every trial, coloured by label (``grey``: all grey, as "each trial");
    failed trials dashed red. Returns whether anything was labelled."""
    colours = label_colours([s.label for s in series])
    seen: set[str] = set()
    for s in series:
        colour = TRACE_COLOUR if grey else colours[s.label]
        colour = colour if s.success else FAILED_COLOUR
        name = ("each trial" if grey else s.label) if s.success else "failed"
        ax.plot(
            s.get("t"),
            s.get(key),
            "-" if s.success else "--",
            color=colour,
            lw=lw,
            alpha=alpha,
            label=None if name in seen else name,
        )
        seen.add(name)
    return bool(seen)


def median_band(
    series: list[TrialSeries], key: str, bin_s: float = 1.0, min_trials: int = 2
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per ``bin_s`` of time: the bin centre (s) and the median, 25th and 75th percentile of
    every sample of ``key`` the trials took in it (a sawtooth's swing is spread, not trend); only
    bins where ``min_trials`` or more trials ran."""
    t = np.concatenate([s.get("t") for s in series])
    values = np.concatenate([s.get(key) for s in series])
    trial = np.concatenate([np.full(s.get("t").size, i) for i, s in enumerate(series)])
    bins = np.floor(t / bin_s).astype(int)
    order = np.argsort(bins, kind="stable")
    keys, starts = np.unique(bins[order], return_index=True)
    rows = []
    for k, v, who in zip(
        keys, np.split(values[order], starts[1:]), np.split(trial[order], starts[1:]), strict=True
    ):
        if np.unique(who).size >= min_trials:
            rows.append([(k + 0.5) * bin_s, *np.percentile(v, [50, 25, 75])])
    out = np.asarray(rows, dtype=float).reshape(-1, 4)
    return out[:, 0], out[:, 1], out[:, 2], out[:, 3]


def draw_velocity(ax: Any, series: list[TrialSeries], title: str = "") -> None:
    """Linear velocity over time of every trial (Fig. 4 style); failed trials dashed red."""
    labelled = _plot_over_time(ax, series, "v", lw=0.9, alpha=0.75)
    _velocity_axes(ax, title, labelled)


def draw_velocity_band(ax: Any, series: list[TrialSeries], title: str = "") -> None:
    """Many trials' velocity (Fig. 4 style): each method's median over its successful trials
    (all its trials when none succeeded) with the interquartile band (``median_band``), over
    thin, light grey traces of every trial (failed ones dashed red)."""
    _plot_over_time(ax, series, "v", lw=0.4, alpha=0.2, grey=True)
    colours = label_colours([s.label for s in series])
    for label, colour in colours.items():
        mine = [s for s in series if s.label == label]
        pool = [s for s in mine if s.success] or mine
        t, median, q25, q75 = median_band(pool, "v")
        if t.size == 0:
            continue
        ax.fill_between(t, q25, q75, step="mid", color=colour, alpha=0.3, lw=0)
        name = f"{label}: median, IQR band (n={len(pool)})"
        ax.step(t, median, where="mid", color=colour, lw=1.8, label=name)
    _velocity_axes(ax, title, True)


def _velocity_axes(ax: Any, title: str, legend: bool) -> None:
    ax.set_xlabel("time (s)")
    ax.set_ylabel("v (m/s)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    if legend:
        ax.legend(loc="best", fontsize=7)


def draw_attitude(
    ax: Any, series: list[TrialSeries], angle: str, limit_rad: float, title: str = ""
) -> None:
    """``angle`` ("roll" or "pitch") over time of every trial, with the robot's limit +-limit_rad
    drawn as dashed lines (Fig. 5 style)."""
    _plot_over_time(ax, series, angle, lw=0.8, alpha=0.7)
    for sign in (1, -1):
        ax.axhline(
            sign * limit_rad,
            color="k",
            ls="--",
            lw=1.0,
            label=f"limit ±{limit_rad:.3f} rad" if sign == 1 else None,
        )
    peak = max((float(np.nanmax(np.abs(s.get(angle)))) for s in series), default=0.0)
    half = max(1.15 * limit_rad, 1.05 * peak)  # the limits always in view, never clip the data
    ax.set_ylim(-half, half)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(f"{angle} (rad)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(loc="upper right", fontsize=7)


def draw_stage_times(
    ax: Any, samples: dict[str, np.ndarray], unit: str = "ms", title: str = ""
) -> None:
    """Distribution of each stage's time (in ``unit``) as horizontal box plots, one per stage,
    with the sample count under each name; log time axis (stages differ by orders)."""
    names = list(samples)
    data = [np.asarray(samples[n], dtype=float) for n in names]
    ax.boxplot(
        data,
        orientation="horizontal",
        showfliers=True,
        widths=0.6,
        medianprops={"color": "#d62728", "lw": 1.5},
    )
    ax.set_yticks(
        np.arange(1, len(names) + 1),
        [f"{n}\n(n={d.size})" for n, d in zip(names, data, strict=True)],
        fontsize=8,
    )
    ax.invert_yaxis()  # first stage on top
    ax.set_xscale("log")
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.set_xlabel(f"time ({unit}, log scale)")
    ax.set_title(title)
    ax.grid(alpha=0.3, axis="x", which="both")


def draw_terrain_window(
    ax: Any,
    terrain: Terrain,
    pose: np.ndarray,
    geometry: GridGeometry,
    title: str = "(a) terrain around the robot",
) -> None:
    """The ground-truth terrain under a local map (map frame axes: x ahead, y left), relative to
    the robot's ground height, with hill shading and a colour bar in m."""
    xs, ys = geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], axis=-1), np.asarray(pose, dtype=float))
    z = terrain.height(world[..., 0], world[..., 1])
    z = z - float(terrain.height(np.asarray(pose[0]), np.asarray(pose[1])))
    gy, gx = np.gradient(z, geometry.resolution_m)
    shade = _hillshade(gx, gy)
    im = ax.imshow(z, origin="lower", extent=geometry.extent_m, cmap="gist_earth")
    ax.imshow(shade, origin="lower", extent=geometry.extent_m, cmap="gray", alpha=0.35)
    ax.plot(0, 0, "s", color="k", ms=6)
    ax.figure.colorbar(im, ax=ax, label="height rel. robot (m)", shrink=0.85)
    ax.set_xlabel("x ahead (m)")
    ax.set_ylabel("y left (m)")
    ax.set_title(title, fontsize=9)


def draw_elevation_surface(
    ax: Any, elevation: np.ndarray, geometry: GridGeometry, title: str = "(a) elevation surface"
) -> None:
    """Hill-shaded elevation map as a stand-in for panel (a) when no ground truth is known."""
    gy, gx = np.gradient(np.nan_to_num(elevation), geometry.resolution_m)
    ax.imshow(_hillshade(gx, gy), origin="lower", extent=geometry.extent_m, cmap="gray")
    ax.plot(0, 0, "s", color="k", ms=6)
    ax.set_xlabel("x ahead (m)")
    ax.set_ylabel("y left (m)")
    ax.set_title(title, fontsize=9)


def _hillshade(
    gx: np.ndarray, gy: np.ndarray, azimuth_deg: float = 315.0, altitude_deg: float = 45.0
) -> np.ndarray:
    """Lambertian shading in [0, 1] of a surface with gradient (gx, gy), light from the NW."""
    az, alt = np.radians(azimuth_deg), np.radians(altitude_deg)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gx, gy)
    shade = np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect)
    return np.clip(shade, 0.0, 1.0)
