"""What every command shares: error translation, consoles, small option parsers."""

from __future__ import annotations

import functools
import math
import sys
import warnings
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated, Any, TypeVar

import typer
import typer.core
from rich.console import Console
from typer._click import exceptions as click_errors  # typer >= 0.24 vendors click here

console = Console()
err_console = Console(stderr=True, soft_wrap=True, highlight=False)

F = TypeVar("F", bound=Callable[..., Any])


def cli_errors(fn: F) -> F:
    """Turn gpnav's own errors into one line on stderr and exit code 2, never a traceback, and
    its input warnings into one line each."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        from gpnav.errors import GpnavError, InputWarning

        show = warnings.showwarning

        def one_line(message, category, *rest, **kw) -> None:  # noqa: ANN001
            if issubclass(category, InputWarning):
                err_console.print(f"gpnav: warning: {message}", markup=False)
            else:
                show(message, category, *rest, **kw)

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("default", InputWarning)  # once per message
                warnings.showwarning = one_line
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


class OneLineErrors(typer.core.TyperGroup):
    """The ``gpnav`` command group: a bad argument or option (click's usage errors, typer's
    ``BadParameter``) gets the same one line on stderr as every other error, and exit code 2,
    instead of the many-line usage box."""

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        **extra: Any,
    ) -> Any:
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, False, **extra)
        try:
            rv = super().main(args, prog_name, complete_var, False, **extra)
        except click_errors.NoArgsIsHelpError as exc:  # plain `gpnav`: the help text
            exc.show()
            sys.exit(exc.exit_code)
        except (click_errors.ClickException, typer.TyperException) as exc:
            err_console.print(f"gpnav: error: {usage_line(exc)}", markup=False)
            sys.exit(exc.exit_code)
        except typer.Abort:
            err_console.print("gpnav: interrupted; finished outputs are kept", markup=False)
            sys.exit(130)
        sys.exit(rv if isinstance(rv, int) else 0)


def usage_line(exc: click_errors.ClickException | typer.TyperException) -> str:
    """Click's message for ``exc`` on one line, with where to find the command's help."""
    text = " ".join(exc.format_message().split())
    ctx = getattr(exc, "ctx", None)
    if isinstance(exc, click_errors.UsageError) and ctx is not None:
        text += f" (see {ctx.command_path} --help)"
    return text


MAX_COORDINATE_M = 1e6


def parse_xy(text: str, what: str = "point") -> tuple[float, float]:
    """'X,Y' -> (x, y), each finite and within 1000 km; anything else is a usage error (exit
    code 2)."""
    parts = text.replace(" ", "").split(",")
    try:
        if len(parts) != 2:
            raise ValueError
        x, y = float(parts[0]), float(parts[1])
        if not all(math.isfinite(v) and abs(v) <= MAX_COORDINATE_M for v in (x, y)):
            raise ValueError
    except ValueError:
        raise typer.BadParameter(
            f"{what} must be two finite numbers X,Y (|X|, |Y| <= {MAX_COORDINATE_M:g} m), "
            f"got {text!r}"
        ) from None
    return x, y


def finite(value: float | None) -> float | None:
    """Option callback: refuse NaN and inf (click's ranges let NaN through)."""
    if value is not None and not math.isfinite(value):
        raise typer.BadParameter(f"must be a finite number, got {value}")
    return value


@contextmanager
def progress_bar(
    description: str, total: int | None = None, persistent: bool = False
) -> Iterator[Callable[[int, int], None]]:
    """A bar for long work; yields the library's ``progress(done, total)`` callback. Transient on
    stderr with the time remaining; ``persistent``: kept on stdout with the time elapsed."""
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn() if persistent else TimeRemainingColumn(),
        console=console if persistent else err_console,
        transient=not persistent,
    ) as bar:
        task = bar.add_task(description, total=total)
        yield lambda done, total: bar.update(task, completed=done, total=total)


def input_argument() -> Any:
    """The scan INPUT argument shared by the commands that read scans."""
    return typer.Argument(
        ..., help="A bag (.bag, ROS2 folder, .db3, .mcap), .pcd, .npz, a folder or a glob."
    )


def topic_option() -> Any:
    """``--topic``: which PointCloud2 topic of a bag."""
    return typer.Option(
        None, "--topic", "-t", help="PointCloud2 topic (needed when a bag has several)."
    )


ConfigOption = Annotated[Path | None, typer.Option("--config", help="YAML or TOML configuration.")]
StartOption = Annotated[str | None, typer.Option("--start", help="Start X,Y in m.")]
GoalOption = Annotated[str | None, typer.Option("--goal", help="Goal X,Y in m.")]
WorkersOption = Annotated[
    int | None,
    typer.Option("--workers", min=1, max=64, help="Worker processes (default: the CPU count)."),
]
BackendOption = Annotated[
    str, typer.Option("--backend", help="local (a process pool) or ray (needs the ray extra).")
]
AddressOption = Annotated[
    str | None,
    typer.Option("--address", help="Ray cluster address (default: a local Ray for the run)."),
]


TerrainResolutionOption = Annotated[
    float | None,
    typer.Option(
        "--terrain-resolution",
        min=0.001,
        max=100.0,
        callback=finite,
        help="Terrain raster cell in m: of a mesh or LAS/LAZ cloud (default 0.1); the cell size "
        "a .npy or .png DEM needs.",
    ),
]
HeightScaleOption = Annotated[
    float | None,
    typer.Option(
        "--height-scale",
        min=1e-9,
        max=1e4,
        callback=finite,
        help="Metres per count of a .png DEM.",
    ),
]
