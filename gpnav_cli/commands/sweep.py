"""`gpnav sweep`: every combination of a sweep file's blocks (tasks, methods, localisations, a
parameter grid); writes one trial folder a combination and sweep.csv."""

from __future__ import annotations

import time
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


def _minutes(seconds: float) -> str:
    return f"{seconds / 60:.1f} min" if seconds >= 60 else f"{seconds:.0f} s"


@cli_errors
def sweep(
    sweep_file: Annotated[
        Path,
        typer.Argument(
            help="Sweep file (YAML): tasks, methods, n, seed, grid, or blocks of them; or a "
            "shipped protocol's name (table1: the paper's Table I)."
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option("--out", help="Output folder (default reports/sweep-<file name>/)."),
    ] = None,
    backend: BackendOption = "local",
    workers: WorkersOption = None,
    address: AddressOption = None,
) -> None:
    """Run every combination of the sweep's blocks; a rerun finishes what is missing."""
    from gpnav.errors import ConfigError
    from gpnav.evaluation.backends import make_backend
    from gpnav.evaluation.sweep import load_sweep
    from gpnav.protocols import protocol_names, protocol_path
    from gpnav.runs.folder import REPORTS
    from gpnav.runs.sweep import estimate, run_sweep

    shipped = None if sweep_file.exists() else protocol_path(str(sweep_file))
    if shipped is None and not sweep_file.exists():
        names = ", ".join(protocol_names())
        raise ConfigError(f"{sweep_file}: no such sweep file, nor a shipped protocol ({names})")
    plan = load_sweep(shipped or sweep_file)
    out_dir = out or REPORTS / f"sweep-{plan.path.stem}"
    for line in plan.skipped:
        console.print(f"skipped: {line}", markup=False, soft_wrap=True)
    combos = len(plan.combinations())
    description = f"sweep {plan.path.stem}: {combos} combinations"
    with make_backend(backend, workers, address) as pool:
        guess = estimate(plan, out_dir, pool.workers)
        basis = f", {guess.from_rows} from earlier rows" if guess.from_rows else ""
        console.print(
            f"{plan.path}: {guess.trials} trials to run in {combos} combinations on "
            f"{pool.workers} worker(s); estimated wall time {_minutes(guess.wall_s)} (per "
            f"trial: the method's seconds per metre of straight line{basis})",
            markup=False,
            soft_wrap=True,
        )
        t0 = time.perf_counter()
        with progress_bar(description, persistent=True) as progress:
            result = run_sweep(plan, out_dir, pool, progress)
    console.print(
        f"{len(result.rows)} combinations ({result.kept} already complete), {result.ran} trials "
        f"run in {_minutes(time.perf_counter() - t0)}; wrote {result.csv}",
        markup=False,
    )
