"""`gpnav sweep`: every combination of a parameter grid over tasks and methods; writes one trial
folder a combination and sweep.csv."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import (
    AddressOption,
    BackendOption,
    WorkersOption,
    cli_errors,
    console,
    progress_bar,
)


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
    from gpnav.evaluation.backends import make_backend
    from gpnav.evaluation.sweep import load_sweep
    from gpnav.runs.folder import REPORTS
    from gpnav.runs.sweep import run_sweep

    plan = load_sweep(sweep_file)
    out_dir = out or REPORTS / f"sweep-{sweep_file.stem}"
    combos = len(plan.combinations())
    description = f"sweep {sweep_file.stem}: {combos} combinations"
    with make_backend(backend, workers, address) as pool:
        with progress_bar(description, persistent=True) as progress:
            result = run_sweep(plan, out_dir, pool, progress)
    console.print(
        f"{len(result.rows)} combinations ({result.kept} already complete), {result.ran} trials "
        f"run; wrote {result.csv}",
        markup=False,
    )
