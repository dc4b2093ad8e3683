"""`gpnav map INPUT`: the SGP local map and traversability of every selected frame."""

from __future__ import annotations

from pathlib import Path

import typer

from gpnav_cli.common import (
    cli_errors,
    console,
    err_console,
    input_argument,
    progress_bar,
    topic_option,
)


def parse_frames(text: str | None) -> slice | None:
    """'START:STOP:STEP' (each part optional, Python slice rules) or a single index -> slice."""
    if text is None:
        return None
    parts = text.strip().split(":")
    try:
        if len(parts) == 1:
            index = int(parts[0])
            return slice(index, index + 1 if index != -1 else None)
        if len(parts) > 3:
            raise ValueError
        values = [int(p) if p.strip() else None for p in parts] + [None] * (3 - len(parts))
    except ValueError:
        raise typer.BadParameter(
            f"frames must be START:STOP:STEP or an index, got {text!r}"
        ) from None
    if values[2] is not None and values[2] <= 0:
        raise typer.BadParameter(f"frame step must be positive, got {values[2]}")
    return slice(*values)


def _input_stem(path: str) -> str:
    p = Path(path.rstrip("/"))
    stem = p.stem if p.suffix else p.name
    return "".join(c if c.isalnum() or c in "-_." else "_" for c in stem) or "input"


@cli_errors
def map_command(
    input: str = input_argument(),
    out: str | None = typer.Option(
        None, "--out", "-o", help="Output folder [default: reports/map-<input name>/]."
    ),
    topic: str | None = topic_option(),
    frames: str | None = typer.Option(
        None, "--frames", help="Frames to map, START:STOP:STEP (Python slice) or one index."
    ),
    config: str | None = typer.Option(None, "--config", "-c", help="YAML or TOML configuration."),
    figures: bool = typer.Option(True, "--figures/--no-figures", help="Write a PNG per frame."),
    force: bool = typer.Option(False, "--force", help="Recompute frames already written."),
    terrain: str | None = typer.Option(
        None,
        "--terrain",
        help="True surface (DEM or mesh, as gpnav trial --terrain): score each posed frame's "
        "elevation RMSE and 2-sigma coverage into summary.json.",
    ),
) -> None:
    """Fit the sparse-GP elevation map of each frame and write elevation, uncertainty, slope,
    flatness, step height and traversability layers (frames/frame_NNNNNN.npz), PNG panels and
    summary.json. A second run resumes: frames already written are skipped unless --force."""
    from rich.table import Table

    from gpnav.config import load_config
    from gpnav.errors import InputError
    from gpnav.runs.folder import REPORTS
    from gpnav.runs.map_run import map_input

    selection = parse_frames(frames)
    cfg = load_config(config)
    truth = None
    if terrain is not None:  # read it first: a bad terrain file fails before any mapping
        from gpnav.simulation.loaders import load_terrain

        truth = load_terrain(terrain)
    out_dir = Path(out) if out is not None else REPORTS / f"map-{_input_stem(input)}"
    with progress_bar("mapping") as progress:
        result = map_input(
            input,
            out_dir,
            cfg,
            topic=topic,
            frames=selection,
            figures=figures,
            force=force,
            progress=progress,
            terrain=truth,
            terrain_source=terrain,
        )
    console.print(
        f"[bold]{result.out_dir}[/bold]: {len(result.written)} frames mapped, "
        f"{len(result.skipped)} already there, {len(result.failed)} failed"
    )
    for index, reason in result.failed.items():
        err_console.print(f"gpnav: warning: frame {index}: {reason}", markup=False)
    if result.timings_s:
        table = Table("stage", "median (ms)", "p95 (ms)", title="time per frame")
        for stage, stats in result.timings_s.items():
            table.add_row(stage, f"{stats['median_s'] * 1e3:.1f}", f"{stats['p95_s'] * 1e3:.1f}")
        console.print(table)
    if truth is not None:
        scores = result.truth
        if scores is None:
            raise InputError(
                "no mapped frame has a pose, so none can be placed on the true terrain",
                result.out_dir,
            )
        console.print(
            f"against {terrain}: {len(scores['frames'])} frames scored, median elevation RMSE "
            f"{_fmt(scores['median_rmse_m'], 3)} m (confident cells), "
            f"{_fmt(scores['median_rmse_all_m'], 3)} m (all), median 2-sigma coverage "
            f"{_fmt(scores['median_coverage_2sigma'], 2)}",
            markup=False,
            highlight=False,
        )
        if scores["frames_without_pose"]:
            err_console.print(
                f"gpnav: warning: {len(scores['frames_without_pose'])} frames have no pose and "
                "were not scored",
                markup=False,
            )
    console.print(f"summary: {result.summary_path}")


def _fmt(value: float | None, decimals: int) -> str:
    return "n/a" if value is None else f"{value:.{decimals}f}"
