"""`gpnav info` (being built)."""

from gpnav_cli.common import cli_errors


@cli_errors
def info() -> None:
    """(being built)"""
    raise SystemExit("gpnav info: not built yet")
