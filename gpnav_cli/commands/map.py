"""`gpnav map` (being built)."""

from gpnav_cli.common import cli_errors


@cli_errors
def map_command() -> None:
    """(being built)"""
    raise SystemExit("gpnav map: not built yet")
