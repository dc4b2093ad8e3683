"""`gpnav plan`: RRT* with footprint checks on a local map; writes plan.json and plan.png."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import cli_errors, console, parse_xy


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
    out: Annotated[
        Path | None, typer.Option("--out", help="Output folder (default reports/plan-<name>/).")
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
    config: Annotated[
        Path | None, typer.Option("--config", help="YAML or TOML configuration.")
    ] = None,
) -> None:
    """Plan a footprint-safe path to the goal, or to the best frontier sub-goal.

    Exit code 0 with a path to the goal or a sub-goal, 1 with no traversable path, 2 on bad input.
    """
    goal_xy = parse_xy(goal, "--goal")
    from gpnav.config import load_config
    from gpnav.planning.run import plan_input

    overrides = {"planner": {"iterations": iterations}} if iterations is not None else None
    cfg = load_config(config, overrides)
    run = plan_input(input, goal_xy, cfg, out_dir=out, frame=frame, seed=seed)
    r = run.result
    colour = {"goal": "green", "subgoal": "yellow"}.get(r.status, "red")
    console.print(f"map: {run.source}", markup=False, highlight=False)
    console.print(
        f"[{colour}]{r.status}[/]: {len(r.waypoints)} waypoints, cost {r.cost:.2f}, "
        f"{r.tree_size} nodes, {len(r.frontier_nodes)} frontier, {len(r.edge_nodes)} edge, "
        f"{r.iterations} iterations in {r.time_s * 1e3:.0f} ms (seed {r.seed})"
    )
    console.print(f"wrote {run.plan_json} and {run.out_dir / 'plan.png'}", markup=False)
    if not r.ok:
        raise typer.Exit(1)
