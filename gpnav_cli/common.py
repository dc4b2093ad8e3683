"""What every command shares: error translation, consoles, small option parsers."""

from __future__ import annotations

import functools
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any, TypeVar

import typer
from rich.console import Console

console = Console()
err_console = Console(stderr=True, soft_wrap=True, highlight=False)

F = TypeVar("F", bound=Callable[..., Any])


def cli_errors(fn: F) -> F:
    """Turn gpnav's own errors into one line on stderr and exit code 2, never a traceback."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from gpnav.errors import GpnavError

        try:
            return fn(*args, **kwargs)
        except GpnavError as exc:
            err_console.print(f"gpnav: error: {exc}", markup=False)
            raise typer.Exit(2) from None
        except OSError as exc:  # a file gpnav could not read or write, outside its own checks
            where = f"{exc.filename}: " if exc.filename else ""
            err_console.print(f"gpnav: error: {where}{exc.strerror or exc}", markup=False)
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            err_console.print("gpnav: interrupted; finished outputs are kept", markup=False)
            raise typer.Exit(130) from None

    return wrapper  # type: ignore[return-value]


def parse_xy(text: str, what: str = "point") -> tuple[float, float]:
    """'X,Y' -> (x, y); anything else is a usage error (exit code 2)."""
    import math

    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError
    except ValueError:
        raise typer.BadParameter(f"{what} must be two finite numbers X,Y, got {text!r}") from None
    return x, y


@contextmanager
def progress_bar(description: str) -> Iterator[Callable[[int, int], None]]:
    """A transient bar on stderr; yields the library's ``progress(done, total)`` callback."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeRemainingColumn

    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err_console,
        transient=True,
    ) as bar:
        task = bar.add_task(description, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)
