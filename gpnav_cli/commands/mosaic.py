"""`gpnav mosaic MAP_DIR`: every posed frame of a map folder fused into one world-frame map."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import cli_errors, console, finite


@cli_errors
def mosaic(
    map_dir: Annotated[Path, typer.Argument(help="A folder written by gpnav map.")],
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Output folder [default: MAP_DIR/mosaic/]."),
    ] = None,
    resolution: Annotated[
        float | None,
        typer.Option(
            "--resolution",
            callback=finite,
            help="Cell size in m [default: the frames'].",
        ),
    ] = None,
    figure: Annotated[bool, typer.Option("--figure/--no-figure", help="Write mosaic.png.")] = True,
) -> None:
    """Fuse every posed frame of a map folder into one world-frame map.

    Frames are fused by the GP's variance (inverse-variance weights) into mosaic.npz (elevation,
    variance, traversability, frames per cell, origin, resolution) and mosaic.png."""
    from gpnav.runs.mosaic import mosaic_folder

    result = mosaic_folder(map_dir, out, resolution_m=resolution, figure=figure)
    m = result.mosaic
    h, w = m.geometry.shape
    seen = int((m.count > 0).sum())
    console.print(
        f"[bold]{result.out_dir}[/bold]: {len(m.frames)} frames fused into {h} x {w} cells of "
        f"{m.geometry.resolution_m:g} m ({seen} seen)"
    )
    console.print(
        f"wrote {result.npz}" + (f" and {result.png}" if result.png else ""), markup=False
    )
