"""`gpnav report` (being built)."""

from gpnav_cli.common import cli_errors


@cli_errors
def report() -> None:
    """(being built)"""
    raise SystemExit("gpnav report: not built yet")
