"""`gpnav sweep`: every combination of a parameter grid over tasks and methods; writes one trial
folder a combination and sweep.csv."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import AddressOption, BackendOption, WorkersOption, cli_errors, console


@cli_errors
def sweep(
    sweep_file: Annotated[
        Path, typer.Argument(help="Sweep file (YAML): tasks, methods, n, seed, grid.")
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder (default reports/sweep-<file name>/)."),
    ] = None,
    backend: BackendOption = "local",
    workers: WorkersOption = None,
    address: AddressOption = None,
) -> None:
    """Run every combination of the sweep's grid; a rerun finishes what is missing."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn

    from gpnav.evaluation.backends import make_backend
    from gpnav.evaluation.sweep import load_sweep, run_sweep

    plan = load_sweep(sweep_file)
    out_dir = out or Path("reports") / f"sweep-{sweep_file.stem}"
    combos = len(plan.combinations())
    columns = ("{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with make_backend(backend, workers, address) as pool:
        with Progress(*columns, console=console, transient=False) as bar:
            job = bar.add_task(f"sweep {sweep_file.stem}: {combos} combinations", total=None)

            def progress(done: int, total: int) -> None:
                bar.update(job, completed=done, total=total)

            result = run_sweep(plan, out_dir, pool, progress)
    console.print(
        f"{len(result.rows)} combinations ({result.kept} already complete), {result.ran} trials "
        f"run; wrote {result.csv}",
        markup=False,
    )
