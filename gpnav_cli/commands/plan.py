"""`gpnav plan`: RRT* with footprint checks on a local map; writes plan.json and plan.png, or
with --frames a plan for every selected frame (plans/frame_NNNNNN.json, plans/summary.json)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import (
    ConfigOption,
    cli_errors,
    console,
    err_console,
    parse_xy,
    progress_bar,
)


@cli_errors
def plan(
    input: Annotated[
        Path | None,
        typer.Argument(
            help="A frame file of `gpnav map`, a map folder, or a scan input (bag, PCD, NPZ,"
            " folder) to map first. Default: the newest map folder under reports/.",
            show_default=False,
        ),
    ] = None,
    goal: Annotated[
        str,
        typer.Option(
            "--goal", help="Goal X,Y in m: world frame when the map has a pose, else map frame."
        ),
    ] = ...,
    frame: Annotated[
        int | None,
        typer.Option("--frame", help="Frame index in a map folder or scan input (default: last)."),
    ] = None,
    frames: Annotated[
        str | None,
        typer.Option(
            "--frames",
            help="Plan every selected frame, START:STOP:STEP (as gpnav map --frames) or one index.",
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option(
            "--out",
            help="Output folder (default reports/plan-<name>/; with --frames the map folder, for a"
            " scan input reports/map-<name>/).",
        ),
    ] = None,
    seed: Annotated[
        int | None,
        typer.Option("--seed", min=0, max=2**32 - 1, help="Planner seed (planner.seed)."),
    ] = None,
    iterations: Annotated[
        int | None,
        typer.Option(
            "--iterations", min=0, max=1_000_000, help="RRT* iterations (planner.iterations)."
        ),
    ] = None,
    config: ConfigOption = None,
    topic: Annotated[
        str | None, typer.Option("--topic", help="PointCloud2 topic of a bag (with --frames).")
    ] = None,
    figures: Annotated[
        bool,
        typer.Option("--figures/--no-figures", help="With --frames: a PNG per frame."),
    ] = False,
    force: Annotated[
        bool, typer.Option("--force", help="With --frames: plan (and map) frames again.")
    ] = False,
) -> None:
    """Plan a footprint-safe path to the goal, or to the best frontier sub-goal.

    Exit code 0 with a path to the goal or a sub-goal (with --frames: for every frame), 1 with
    no traversable path (in some frame), 2 on bad input.
    """
    goal_xy = parse_xy(goal, "--goal")
    from gpnav_cli.commands.map import parse_frames

    selection = parse_frames(frames)
    if selection is not None and frame is not None:
        raise typer.BadParameter("give --frame K or --frames START:STOP:STEP, not both")
    from gpnav.config import load_config

    overrides = {"planner": {"iterations": iterations}} if iterations is not None else None
    cfg = load_config(config, overrides)
    if selection is not None:
        _plan_frames(input, goal_xy, cfg, selection, out, seed, figures, force, topic)
        return
    from gpnav.runs.folder import RunFolder
    from gpnav.runs.plans import plan_input

    run = plan_input(input, goal_xy, cfg, out_dir=out, frame=frame, seed=seed)
    r = run.result
    colour = {"goal": "green", "subgoal": "yellow"}.get(r.status, "red")
    console.print(f"map: {run.source}", markup=False, highlight=False)
    console.print(
        f"[{colour}]{r.status}[/]: {len(r.waypoints)} waypoints, cost {r.cost:.2f}, "
        f"{r.tree_size} nodes, {len(r.frontier_nodes)} frontier, {len(r.edge_nodes)} edge, "
        f"{r.iterations} iterations in {r.time_s * 1e3:.0f} ms (seed {r.seed})"
    )
    console.print(f"wrote {run.plan_json} and {RunFolder(run.out_dir).plan_png}", markup=False)
    if not r.ok:
        raise typer.Exit(1)


def _plan_frames(
    input: Path | None,
    goal_xy: tuple[float, float],
    cfg: object,
    selection: slice,
    out: Path | None,
    seed: int | None,
    figures: bool,
    force: bool,
    topic: str | None,
) -> None:
    """`gpnav plan --frames`: one library call, a progress bar, a table of what it gave."""
    from rich.table import Table

    from gpnav.runs.folder import REPORTS, RunFolder
    from gpnav.runs.plan_frames import plan_frames
    from gpnav_cli.commands.map import _input_stem

    scan_input = input is not None and input.exists() and not RunFolder(input).is_map
    if out is None and scan_input:
        out = REPORTS / f"map-{_input_stem(str(input))}"  # where gpnav map puts it
    with progress_bar("map + plan" if scan_input else "planning") as progress:
        run = plan_frames(
            input,
            goal_xy,
            cfg,
            frames=selection,
            out_dir=out,
            seed=seed,
            figures=figures,
            force=force,
            topic=topic,
            progress=progress,
        )
    counts: dict[str, int] = {}
    for f in run.frames:
        counts[f.outcome] = counts.get(f.outcome, 0) + 1
    outcome = ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))
    console.print(
        f"[bold]{run.plans_dir}[/bold]: {len(run.frames)} frames ({outcome}); "
        f"{len(run.written)} planned, {len(run.skipped)} already there",
        highlight=False,
    )
    if run.times_s:
        table = Table("time per frame", "median (ms)", "p95 (ms)")
        for name, stats in run.times_s.items():
            table.add_row(name, f"{stats['median_s'] * 1e3:.1f}", f"{stats['p95_s'] * 1e3:.1f}")
        console.print(table)
    console.print(f"summary: {run.summary_path}", markup=False)
    if run.no_map:
        err_console.print(f"gpnav: frames with no map: {_ranges(run.no_map)}", markup=False)
    if run.no_path:
        err_console.print(
            f"gpnav: no traversable path in frames: {_ranges(run.no_path)}", markup=False
        )
    if not run.ok:
        raise typer.Exit(1)


def _ranges(indices: list[int]) -> str:
    """[1, 2, 3, 7] -> '1-3, 7'."""
    parts, start = [], None
    for i, k in enumerate(indices):
        if start is None:
            start = k
        if i + 1 == len(indices) or indices[i + 1] != k + 1:
            parts.append(str(start) if start == k else f"{start}-{k}")
            start = None
    return ", ".join(parts)
