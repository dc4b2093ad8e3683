"""The gpnav exception family. The CLI turns each into one line and exit code 2."""

from __future__ import annotations

from pathlib import Path


class GpnavError(Exception):
    """Base of every error gpnav raises on purpose."""


class InputError(GpnavError):
    """Bad user input: a missing or unreadable file, a wrong format, an unknown topic.

    The message names the file (when there is one) and the problem, on one line.
    """

    def __init__(self, message: str, path: str | Path | None = None) -> None:
        self.path = None if path is None else Path(path)
        super().__init__(f"{path}: {message}" if path is not None else message)


class InputWarning(UserWarning):
    """Input gpnav reads but that is not quite as its format says (the CLI prints one line)."""


class ConfigError(GpnavError):
    """A configuration file or option that gpnav cannot use (unknown key, wrong type)."""


class FitError(GpnavError):
    """A frame whose elevation model cannot be fitted (too few points, numerical failure)."""


class OutputError(GpnavError):
    """An output that cannot be written (a folder that is a file, no permission, a full disk)."""

    def __init__(self, message: str, path: str | Path) -> None:
        self.path = Path(path)
        super().__init__(f"{path}: {message}")


def first_line(exc: BaseException, with_type: bool = False) -> str:
    """The first line of an exception's message, for a one-line error (its type's name when the
    message is empty); ``with_type`` puts the type's name first."""
    lines = str(exc).strip().splitlines()
    name = type(exc).__name__
    if not lines or not lines[0]:
        return name
    return f"{name}: {lines[0]}" if with_type else lines[0]
