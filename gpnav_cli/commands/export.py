"""`gpnav export RUN_DIR ...`: map, mosaic, plan and trial folders as one ROS2 MCAP bag."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import cli_errors, console, err_console


@cli_errors
def export(
    run_dirs: Annotated[
        list[Path],
        typer.Argument(help="Folders of gpnav map, mosaic, plan or trial.", show_default=False),
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Bag folder to write [default: reports/bag-<name>/]."),
    ] = None,
    frame_id: Annotated[
        str, typer.Option("--frame-id", help="Frame id of the local maps (the levelled sensor).")
    ] = "gpnav_map",
    world_frame: Annotated[
        str, typer.Option("--world-frame", help="Frame id of the fixed (world) frame.")
    ] = "world",
) -> None:
    """Write map, mosaic, plan and trial folders as one ROS2 bag for RViz and Foxglove.

    The bag folder (metadata.yaml + one .mcap) holds GridMap, foxglove Grid and OccupancyGrid
    per map frame, Path per plan, Odometry and tf for trials, message definitions embedded."""
    from gpnav.runs.export import export_runs
    from gpnav.runs.folder import REPORTS

    out_dir = out if out is not None else REPORTS / f"bag-{run_dirs[0].resolve().name}"
    result = export_runs(run_dirs, out_dir, frame_id=frame_id, world_frame=world_frame)
    for note in result.notes:
        err_console.print(f"gpnav: warning: {note}", markup=False)
    console.print(
        f"[bold]{result.out_dir}[/bold]: {result.message_count} messages on "
        f"{len(result.topics)} topics"
    )
    for topic, n in result.topics.items():
        console.print(f"  {topic}: {n}", markup=False, highlight=False)
    console.print(f"wrote {result.mcap}", markup=False)
