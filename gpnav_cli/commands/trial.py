"""`gpnav trial`: closed-loop PyBullet trials of a task; writes trials.csv, summary.json and
trajectories/."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import cli_errors, console, parse_xy


@cli_errors
def trial(
    env: Annotated[
        str | None, typer.Option("--env", help="Environment A or B (default: the task's).")
    ] = None,
    task: Annotated[
        str | None, typer.Option("--task", help="Task T1..T4 (its start and goal).")
    ] = None,
    n: Annotated[int, typer.Option("--n", min=1, help="Number of trials.")] = 10,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            help="Navigation method(s), comma-separated: gp-rrt, grid-rrt, putn-like, oracle; "
            "each runs the same seeds into its own folder (suffix -<method>[-noisy]).",
        ),
    ] = "gp-rrt",
    workers: Annotated[int, typer.Option("--workers", min=1, help="Worker processes.")] = 1,
    seed: Annotated[int, typer.Option("--seed", help="Base seed; trial i uses seed + i.")] = 0,
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder (default reports/trial-<env>-<task>/)."),
    ] = None,
    record: Annotated[
        bool, typer.Option("--record", help="Also write each trial's scans as a ROS2 MCAP bag.")
    ] = False,
    config: Annotated[
        Path | None, typer.Option("--config", help="YAML or TOML configuration.")
    ] = None,
    terrain: Annotated[
        Path | None,
        typer.Option("--terrain", help="A DEM (.npz/.npy/.png) or mesh (.dae/.obj/.stl/folder)."),
    ] = None,
    start: Annotated[str | None, typer.Option("--start", help="Start X,Y in m.")] = None,
    goal: Annotated[str | None, typer.Option("--goal", help="Goal X,Y in m.")] = None,
    localization: Annotated[
        str | None,
        typer.Option("--localization", help="gt (ground truth) or noisy (drift and noise)."),
    ] = None,
) -> None:
    """Run N closed-loop trials; an interrupted run resumes with the trials it lacks."""

    from gpnav.config import GpnavConfig, load_config, merge
    from gpnav.errors import InputError
    from gpnav.simulation.environments import ENV_PRESETS
    from gpnav.simulation.environments import task as get_task

    start_xy = parse_xy(start, "--start") if start is not None else None
    goal_xy = parse_xy(goal, "--goal") if goal is not None else None
    chosen = get_task(task) if task is not None else None
    if env is None and terrain is None:
        if chosen is None:
            raise InputError("give --task, --env or --terrain")
        env = chosen.env
    if env is not None:
        env = env.strip().upper()
        if env not in ENV_PRESETS:
            raise InputError(f"unknown environment {env!r} (known: {', '.join(ENV_PRESETS)})")
        if terrain is not None:
            raise InputError("give either --env or --terrain, not both")
        if chosen is not None and chosen.env != env and (start_xy is None or goal_xy is None):
            raise InputError(f"task {chosen.name} belongs to environment {chosen.env}, not {env}")
    start_xy = start_xy or (chosen.start_xy if chosen else None)
    goal_xy = goal_xy or (chosen.goal_xy if chosen else None)
    if start_xy is None or goal_xy is None:
        raise InputError("give --task, or both --start X,Y and --goal X,Y")
    base = merge(GpnavConfig(), ENV_PRESETS[env]) if env is not None else GpnavConfig()
    overrides = {"trial": {"localization": localization}} if localization is not None else None
    cfg = load_config(config, overrides, base)
    loaded = None
    if terrain is not None:
        from gpnav.simulation.loaders import load_terrain

        loaded = load_terrain(terrain)
    where = env if env is not None else terrain.stem
    label = chosen.name if chosen is not None and start is None and goal is None else "custom"
    base_dir = out or Path("reports") / f"trial-{where}-{label}"
    methods = [m.strip() for m in method.split(",") if m.strip()]
    if not methods:
        raise InputError("--method: give at least one method name")
    for method in methods:
        out_dir = _run_folder(base_dir, method, cfg.trial.localization)
        _run_method(
            method,
            out_dir,
            n,
            cfg,
            start_xy,
            goal_xy,
            env,
            loaded,
            label,
            where,
            seed,
            workers,
            record,
        )


def _run_folder(base: Path, method: str, localization: str) -> Path:
    """One folder per (env, task, method, localisation): ``base`` is gp-rrt with ground truth,
    others ``base-<method>[-<localisation>]``."""
    suffix = ("" if method == "gp-rrt" else f"-{method}") + (
        "" if localization == "gt" else f"-{localization}"
    )
    return base.with_name(base.name + suffix) if suffix else base


def _run_method(
    method, out_dir, n, cfg, start_xy, goal_xy, env, loaded, label, where, seed, workers, record
) -> None:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    from gpnav.evaluation.runner import run_trials

    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=False) as bar:
        job = bar.add_task(f"trials {where} {label} {method}", total=n)

        def progress(done: int, total: int) -> None:
            bar.update(job, completed=done, total=total)

        run = run_trials(
            n,
            cfg,
            out_dir,
            start_xy,
            goal_xy,
            env=env,
            terrain=loaded,
            task=label,
            seed=seed,
            workers=workers,
            record=record,
            method=method,
            progress=progress,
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
    console.print(f"wrote {out_dir / 'trials.csv'} and {out_dir / 'summary.json'}", markup=False)
