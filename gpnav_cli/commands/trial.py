"""`gpnav trial`: closed-loop PyBullet trials of a task; writes trials.csv, summary.json and
trajectories/."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from gpnav_cli.common import (
    AddressOption,
    BackendOption,
    ConfigOption,
    GoalOption,
    HeightScaleOption,
    StartOption,
    TerrainResolutionOption,
    WorkersOption,
    cli_errors,
    console,
    finite,
    parse_xy,
    progress_bar,
)

if TYPE_CHECKING:
    from gpnav.evaluation.backends import Backend
    from gpnav.evaluation.scenario import Scenario


def _list_methods(value: bool) -> None:
    """Print every method --method takes, with where it comes from, and exit."""
    if not value:
        return
    from rich.table import Table

    from gpnav.evaluation.methods import ENTRY_POINT_GROUP, method_infos

    table = Table("method", "from", "what it is", box=None)
    for info in method_infos():
        table.add_row(info.name, info.source, info.note or info.summary)
    console.print(table)
    console.print(f"Packages add methods through the entry-point group {ENTRY_POINT_GROUP!r}.")
    raise typer.Exit()


@cli_errors
def trial(
    env: Annotated[
        str | None, typer.Option("--env", help="Environment A or B (default: the task's).")
    ] = None,
    task: Annotated[
        str | None, typer.Option("--task", help="Task T1..T4 (its start and goal).")
    ] = None,
    n: Annotated[int, typer.Option("--n", min=1, max=100_000, help="Number of trials.")] = 10,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            help="Navigation method(s), comma-separated: gp-rrt, grid-rrt, putn-like, oracle or "
            "an installed one (--list-methods); each runs the same seeds into its own folder "
            "(suffix -<method>[-noisy]).",
        ),
    ] = "gp-rrt",
    list_methods: Annotated[
        bool,
        typer.Option(
            "--list-methods",
            is_eager=True,
            callback=_list_methods,
            help="List the methods (built-in and installed) and exit.",
        ),
    ] = False,
    workers: WorkersOption = None,
    backend: BackendOption = "local",
    address: AddressOption = None,
    seed: Annotated[
        int, typer.Option("--seed", min=0, max=2**31, help="Base seed; trial i uses seed + i.")
    ] = 0,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder (default reports/trial-<env>-<task>/)."),
    ] = None,
    record: Annotated[
        bool, typer.Option("--record", help="Also write each trial's scans as a ROS2 MCAP bag.")
    ] = False,
    config: ConfigOption = None,
    terrain: Annotated[
        Path | None,
        typer.Option(
            "--terrain",
            help="A DEM (.npz/.npy/.png/.tif), a LiDAR cloud (.las/.laz) or a mesh "
            "(.dae/.obj/.stl/.ply/folder).",
        ),
    ] = None,
    terrain_resolution: TerrainResolutionOption = None,
    height_scale: HeightScaleOption = None,
    apron: Annotated[
        float,
        typer.Option(
            "--apron",
            min=0.0,
            max=200.0,
            callback=finite,
            help="Extend a --terrain by this many m on every side with its border heights.",
        ),
    ] = 0.0,
    start: StartOption = None,
    goal: GoalOption = None,
    preset: Annotated[
        str | None,
        typer.Option(
            "--preset",
            help="Apply environment A's or B's preset (critical values, tau_crit, iterations, "
            "replanning distance, speed limit), e.g. to a --terrain (default: the --env's own).",
        ),
    ] = None,
    localization: Annotated[
        str | None,
        typer.Option("--localization", help="gt (ground truth) or noisy (drift and noise)."),
    ] = None,
) -> None:
    """Run N closed-loop trials; an interrupted run resumes with the trials it lacks."""
    from gpnav.errors import InputError
    from gpnav.evaluation.methods import check_method
    from gpnav.evaluation.scenario import resolve_scenario, run_folder
    from gpnav.simulation.terrain import describe_source

    methods = [m.strip() for m in method.split(",") if m.strip()]
    if not methods:
        raise InputError("--method: give at least one method name")
    for m in methods:
        check_method(m, "--method")
    scenario = resolve_scenario(
        task=task,
        env=env,
        terrain_path=terrain,
        start_xy=parse_xy(start, "--start") if start is not None else None,
        goal_xy=parse_xy(goal, "--goal") if goal is not None else None,
        config_path=config,
        overrides={"trial": {"localization": localization}} if localization is not None else None,
        apron_m=apron,
        preset=preset,
        terrain_resolution_m=terrain_resolution,
        height_scale=height_scale,
    )
    if scenario.terrain is not None:
        console.print(f"terrain: {describe_source(scenario.terrain.source)}", markup=False)
    from gpnav.evaluation.backends import make_backend

    with make_backend(backend, workers, address) as pool:
        for name in methods:
            out_dir = run_folder(out, name, scenario.cfg) if out else scenario.default_dir(name)
            _run_method(scenario, name, out_dir, n, seed, pool, record)


def _run_method(
    scenario: Scenario, method: str, out_dir: Path, n: int, seed: int, pool: Backend, record: bool
) -> None:
    from gpnav.runs.folder import RunFolder
    from gpnav.runs.trials import run_trials

    description = f"trials {scenario.where} {scenario.label} {method}"
    with progress_bar(description, n, persistent=True) as progress:
        run = run_trials(
            scenario, n, out_dir, seed, method, record=record, backend=pool, progress=progress
        )
    s = run.summary
    m = s.get("metrics_success") or {}

    def fmt(key: str) -> str:
        v = m.get(key)
        return "n/a" if not v or v["n"] == 0 else f"{v['mean']:.3f} +- {v['std']:.3f}"

    console.print(
        f"success {s['success_rate'] * 100:.0f}% of {s['trials']} "
        f"({', '.join(f'{k} {v}' for k, v in s['end_reasons'].items())}); ran {len(run.ran)}, "
        f"kept {len(run.skipped)}",
        markup=False,
    )
    oracle = s.get("oracle_length_m")
    console.print(
        f"successful trials: v_avg {fmt('v_avg')} m/s, path {fmt('path_length')} m"
        + (f" (oracle {oracle:.1f} m)" if oracle else "")
        + f", max roll {fmt('max_roll')} rad, max pitch {fmt('max_pitch')} rad",
        markup=False,
    )
    folder = RunFolder(out_dir)
    console.print(f"wrote {folder.trials_csv} and {folder.summary_path}", markup=False)
