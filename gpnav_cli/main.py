"""The ``gpnav`` command line. Heavy libraries are imported inside the commands, so
``gpnav --help`` and ``gpnav --version`` stay instant."""

from __future__ import annotations

import typer

from gpnav import __version__
from gpnav_cli.commands import export, info, map, mosaic, plan, report, sweep, trial
from gpnav_cli.common import OneLineErrors

app = typer.Typer(
    name="gpnav",
    cls=OneLineErrors,
    help="Gaussian-process traversability analysis and mapless navigation (ICRA 2024).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    context_settings={"help_option_names": ["-h", "--help"]},
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"gpnav {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """Map terrain with a sparse GP, plan with RRT*, run closed-loop trials, report."""


app.command("info")(info.info)
app.command("map")(map.map_command)
app.command("plan")(plan.plan)
app.command("trial")(trial.trial)
app.command("report")(report.report)
app.command("mosaic")(mosaic.mosaic)
app.command("export")(export.export)
app.command("sweep")(sweep.sweep)

if __name__ == "__main__":
    app()
