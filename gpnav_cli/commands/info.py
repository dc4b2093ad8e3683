"""`gpnav info INPUT`: what a scan input holds and what gpnav would use from it; for a terrain
(a DEM, LiDAR cloud or mesh), its extent, units, offset and slopes, and the oracle's path."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from gpnav_cli.common import (
    ConfigOption,
    GoalOption,
    HeightScaleOption,
    StartOption,
    TerrainResolutionOption,
    cli_errors,
    console,
    input_argument,
    parse_xy,
    topic_option,
)


@cli_errors
def info(
    input: str = input_argument(),
    topic: str | None = topic_option(),
    max_frames: int = typer.Option(
        50, "--max-frames", min=0, help="Frames read for point statistics (0: all)."
    ),
    start: StartOption = None,
    goal: GoalOption = None,
    terrain_resolution: TerrainResolutionOption = None,
    height_scale: HeightScaleOption = None,
    preset: Annotated[
        str | None,
        typer.Option("--preset", help="Terrain: environment A's or B's robot limits."),
    ] = None,
    config: ConfigOption = None,
    figure: Annotated[
        Path | None,
        typer.Option("--figure", help="Terrain: the PNG (default reports/terrain-<name>.png)."),
    ] = None,
) -> None:
    """Topics with types and counts, the cloud topic and attitude source gpnav would use, the
    frame count and point statistics; for a terrain, its extent, cell size, units, offset, slope
    statistics, whether --start and --goal stand on safe ground, the oracle's length between them,
    and a PNG of it."""
    from gpnav.errors import InputError
    from gpnav.simulation.loaders import is_terrain_path

    if is_terrain_path(input):
        if topic is not None:
            raise InputError("--topic applies to bags, not to a terrain", input)
        if (start is None) != (goal is None):
            raise InputError("give both --start X,Y and --goal X,Y, or neither")
        xy = [parse_xy(v, f"--{k}") for k, v in (("start", start), ("goal", goal)) if v]
        _terrain_info(Path(input), xy, terrain_resolution, height_scale, preset, config, figure)
        return
    for name, value in (("--start", start), ("--goal", goal), ("--preset", preset)):
        if value is not None:
            raise InputError(f"{name} applies to a terrain, not to a scan input", input)
    _scan_info(input, topic, max_frames)


def _scan_info(input: str, topic: str | None, max_frames: int) -> None:
    from rich.table import Table

    from gpnav.ingest.sources import inspect_input

    summary = inspect_input(input, topic, max_frames)
    console.print(f"[bold]{summary['path']}[/bold]: {summary['kind']}, {summary['frames']} frames")
    if "topics" in summary:
        table = Table("topic", "type", "messages", "used as", title="topics")
        for t in summary["topics"]:
            use = ""
            if t["name"] == summary["cloud_topic"]:
                use = "cloud"
            elif t["name"] in summary["attitude_topics"]:
                use = "attitude"
            table.add_row(t["name"], t["type"], str(t["count"]), use)
        console.print(table)
        console.print(f"cloud topic: {summary['cloud_topic']} (frame {summary['frame_id'] or '?'})")
    else:
        console.print(f"formats: {', '.join(summary['formats'])}; order: {summary['order']}")
    console.print(f"attitude: {summary['attitude_source']}")
    stats = summary["points"]
    if stats["frames_read"] == 0:
        return
    table = Table("statistic", "value", title=f"points over {stats['frames_read']} frames")
    for key in ("points_min", "points_median", "points_max"):
        table.add_row(key.replace("_", " "), f"{stats[key]:g}")
    for key in ("x_m", "y_m", "z_m"):
        lo, hi = stats[key]
        table.add_row(f"{key[0]} range (m)", f"{lo:.2f} .. {hi:.2f}")
    table.add_row("max range (m)", f"{stats['max_range_m']:.2f}")
    console.print(table)


def _las_info(s: dict[str, Any], u: dict[str, Any]) -> None:
    """The file's own facts (``las_terrain``'s ``source["file"]``) and its units."""
    from rich.table import Table

    crs = f", {u['crs']}" if u["crs"] else ""
    console.print(
        f"LAS {s['version']}, point format {s['point_format']}, {s['points']:,} points; units "
        f"{u['horizontal']} (heights {u['vertical']}; {u['source']}{crs})",
        markup=False,
    )
    table = Table("class", "name", "points", title="classes")
    for c in s["classes"]:
        table.add_row(str(c["class"]), c["name"], f"{c['points']:,}")
    console.print(table)
    lo, hi, lo_m, hi_m = (*s["extent"].values(), *s["extent_m"].values())
    for k, axis in enumerate("xyz"):
        console.print(
            f"{axis}: {lo[k]:.3f} .. {hi[k]:.3f} (file units), {lo_m[k]:.3f} .. {hi_m[k]:.3f} m",
            markup=False,
        )


def _terrain_info(
    path: Path,
    xy: list[tuple[float, float]],
    resolution: float | None,
    height_scale: float | None,
    preset: str | None,
    config: Path | None,
    figure: Path | None,
) -> None:
    from gpnav.evaluation.scenario import check_preset, preset_config
    from gpnav.evaluation.terrain_look import look_at_terrain
    from gpnav.figures.terrain_figure import write_terrain_figure
    from gpnav.simulation.loaders import load_terrain
    from gpnav.simulation.terrain import describe_source

    cfg = preset_config(check_preset(preset) if preset else None, config)
    terrain = load_terrain(path, resolution, height_scale)
    console.print(f"[bold]{path}[/bold]: terrain")
    if "file" in terrain.source:  # a LAS/LAZ file
        _las_info(terrain.source["file"], terrain.source["units"])
    look = look_at_terrain(terrain, cfg.robot, *(xy or (None, None)))
    _print_look(look.facts, describe_source(terrain.source))
    out = figure or Path("reports") / f"terrain-{terrain.name}.png"
    write_terrain_figure(out, terrain, look)
    console.print(f"wrote {out}", markup=False)


def _print_look(f: dict[str, Any], source: str) -> None:
    import math

    def deg(rad: float) -> str:
        return f"{math.degrees(rad):.1f} deg"

    (x0, x1), (y0, y1), (z0, z1) = f["extent_m"]["x"], f["extent_m"]["y"], f["extent_m"]["z"]
    h, w = f["cells"]
    lines = [
        f"read as: {source}",
        f"raster: {w} x {h} cells of {f['cell_size_m']:g} m ({f['size_m'][0]:.1f} x "
        f"{f['size_m'][1]:.1f} m)",
        f"extent: x {x0:.2f} .. {x1:.2f} m, y {y0:.2f} .. {y1:.2f} m, z {z0:.2f} .. {z1:.2f} m",
    ]
    s, robot = f["slope"], f["robot"]
    lines.append(
        f"slope: median {deg(s['median_rad'])}, 95th percentile {deg(s['p95_rad'])}, max "
        f"{deg(s['max_rad'])}; {s['over_crit_share']:.1%} of cells steeper than the robot's "
        f"{deg(robot['slope_crit_rad'])}"
    )
    lines.append(
        f"safe ground (the oracle's test: slope and a {robot['step_crit_m']:g} m step over the "
        f"footprint): {f['safe_share']:.1%} of the terrain"
    )
    if "start" in f:
        for key in ("start", "goal"):
            x, y = f[key]["xy"]
            lines.append(f"{key} ({x:g}, {y:g}): {f[key]['ground']}")
        length = f["oracle_length_m"]
        lines.append(
            f"oracle: {length:.1f} m (straight line {f['straight_m']:.1f} m)"
            if length is not None
            else "oracle: no safe path between start and goal"
        )
    for line in lines:
        console.print(line, markup=False)
