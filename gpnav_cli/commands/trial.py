"""`gpnav trial` (being built)."""

from gpnav_cli.common import cli_errors


@cli_errors
def trial() -> None:
    """(being built)"""
    raise SystemExit("gpnav trial: not built yet")
