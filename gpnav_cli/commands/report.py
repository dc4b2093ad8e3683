"""`gpnav report`: figure-style report (HTML, Markdown, figures, tables) of run folders."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from gpnav_cli.common import cli_errors, console


@cli_errors
def report(
    run_dirs: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Run folders of gpnav map, plan or trial (default: every run folder under"
            " reports/).",
            show_default=False,
        ),
    ] = None,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path(
        "reports/report"
    ),
    frame: Annotated[
        int | None,
        typer.Option(
            "--frame", help="Map frame (index in the input) of the Fig. 3 figure; default the last."
        ),
    ] = None,
    terrain: Annotated[
        str | None,
        typer.Option(
            "--terrain",
            help="Ground truth under the map frames (Fig. 3), and of trials that name none: A, B,"
            " sample or a terrain file.",
        ),
    ] = None,
) -> None:
    """Write report.html (self-contained), report.md, figures (PNG, PDF) and tables (CSV, MD,
    LaTeX): Table I, the method comparison, Fig. 2-5 style figures and stage times."""
    from gpnav.reporting.report import build_report

    with console.status("building the report") as status:
        result = build_report(
            run_dirs or None,
            out_dir=out,
            frame=frame,
            terrain=terrain,
            progress=lambda msg: status.update(f"report: {msg}"),
        )
    console.print(
        f"[bold]report[/bold] of {len(result.runs)} run(s): {result.html}, {result.markdown}; "
        f"{len(result.figures) // 2} figure(s), {len(result.tables) // 3} table(s)"
    )
    for note in result.skipped:
        console.print(f"  skipped: {note}", markup=False)
