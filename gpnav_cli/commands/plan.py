"""`gpnav plan` (being built)."""

from gpnav_cli.common import cli_errors


@cli_errors
def plan() -> None:
    """(being built)"""
    raise SystemExit("gpnav plan: not built yet")
