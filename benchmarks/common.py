"""What every benchmark script shares: its argument parser, thread pinning, a timer and the JSON
record of a run.

Import it before numpy (``import common`` sorts first among the third-party imports): importing
it sets ``OMP_NUM_THREADS``, ``OPENBLAS_NUM_THREADS`` and ``MKL_NUM_THREADS`` to 1 unless the
environment already sets them, so the BLAS and OpenMP pools start with one thread, and a figure
does not depend on how many cores the machine had free.

A run's record, ``benchmarks/records/<script>.json`` (written atomically), holds the commit (and
whether the tree had uncommitted changes outside the records), the machine, the exact command,
the date, the load average before and after, and the figures: the tables the script printed, as
data. ``benchmarks/results.py`` writes ``benchmarks/RESULTS.md`` from the records.
"""

from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
RECORDS = ROOT / "benchmarks" / "records"
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
PACKAGES = ("numpy", "scipy", "torch", "gpytorch", "pybullet", "open3d")
# Paths whose changes do not make the measured code differ from the commit.
NOT_CODE = ("benchmarks/records", "benchmarks/RESULTS.md")

Cell = str | int | float | None


def pin_threads(count: int = 1) -> None:
    """Default the BLAS and OpenMP thread counts to ``count`` (an explicit setting wins); takes
    effect only for libraries loaded afterwards."""
    for name in THREAD_VARIABLES:
        os.environ.setdefault(name, str(count))


def limit_threads(count: int = 1) -> None:
    """Limit the pools already loaded: torch's intra-op threads, and every BLAS and OpenMP pool
    through threadpoolctl (for a worker process whose libraries are loaded)."""
    from threadpoolctl import threadpool_limits

    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(count)
    threadpool_limits(count)


def parser(doc: str | None, record: bool = True) -> argparse.ArgumentParser:
    """The scripts' argument parser: its description is the docstring's first line; with
    ``record``, ``--no-record`` prints the figures without writing the record."""
    first = (doc or "").strip().splitlines()
    result = argparse.ArgumentParser(description=first[0] if first else None)
    if record:
        result.add_argument(
            "--no-record", action="store_true", help="print the figures only; write no record"
        )
    return result


def start(
    script: str, doc: str | None, arguments: argparse.ArgumentParser | None = None
) -> tuple[argparse.Namespace, Record]:
    """Parse the command line with ``arguments`` (default: ``parser(doc)``) and begin the run's
    record (``script``: the script's ``__file__``)."""
    args = (arguments or parser(doc)).parse_args()
    return args, Record(script, doc, args)


@dataclass(frozen=True)
class Timing:
    """Wall-clock seconds of repeated calls."""

    times_s: tuple[float, ...]

    @property
    def median_s(self) -> float:
        return statistics.median(self.times_s)

    @property
    def min_s(self) -> float:
        return min(self.times_s)

    @property
    def max_s(self) -> float:
        return max(self.times_s)

    def summary_ms(self, digits: int = 2) -> dict[str, float]:
        """Median, min and max in milliseconds, rounded, for a record."""
        return {
            "median_ms": round(self.median_s * 1e3, digits),
            "min_ms": round(self.min_s * 1e3, digits),
            "max_ms": round(self.max_s * 1e3, digits),
            "repeats": len(self.times_s),
        }


def time_each(fn: Callable[[Any], Any], items: Iterable[Any]) -> Timing:
    """Call ``fn(item)`` for each item (a seed, a map); each call's wall-clock time."""
    times = []
    for item in items:
        t0 = time.perf_counter()
        fn(item)
        times.append(time.perf_counter() - t0)
    return Timing(tuple(times))


def timed(fn: Callable[[], Any], repeats: int = 7) -> Timing:
    """Call ``fn`` ``repeats`` times; each call's wall-clock time."""
    return time_each(lambda _: fn(), range(repeats))


class Stopwatch:
    """``with Stopwatch() as watch: ...`` then ``watch.s``: the block's wall-clock seconds."""

    def __enter__(self) -> Stopwatch:
        self._t0 = time.perf_counter()
        self.s = 0.0
        return self

    def __exit__(self, *exc: object) -> None:
        self.s = time.perf_counter() - self._t0


def _git(*args: str) -> str:
    out = subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True)
    return out.stdout.strip() if out.returncode == 0 else ""


def commit() -> dict[str, Any]:
    """``git rev-parse HEAD`` and whether tracked or new files differ from it (the records and
    RESULTS.md aside, which a run itself rewrites)."""
    excluded = [f":(exclude){p}" for p in NOT_CODE]
    status = _git("status", "--porcelain", "--", ".", *excluded)
    return {"sha": _git("rev-parse", "HEAD") or None, "dirty": bool(status)}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def _version(package: str) -> str | None:
    for distribution in (package, f"{package}-cpu"):
        try:
            return importlib.metadata.version(distribution)
        except importlib.metadata.PackageNotFoundError:
            continue
    return None


def machine() -> dict[str, Any]:
    """CPU model, core counts, OS, Python and the key packages' versions."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {
        "cpu": _cpu_model(),
        "cores": os.cpu_count(),
        "usable_cores": usable,
        "system": f"{platform.system()} {platform.release()}",
        "python": platform.python_version(),
        "packages": {name: _version(name) for name in PACKAGES},
    }


def command_line(argv: Sequence[str]) -> str:
    """``argv`` as a shell command from the repository root, with the thread settings that
    differ from the pinned default of 1."""
    script = Path(argv[0]).resolve()
    try:
        shown = str(script.relative_to(ROOT))
    except ValueError:
        shown = argv[0]
    env = [f"{k}={os.environ[k]}" for k in THREAD_VARIABLES if os.environ.get(k, "1") != "1"]
    return " ".join([*env, "python", shlex.join([shown, *argv[1:]])])


def _load() -> list[float] | None:
    return [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg") else None


def _today() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


class Record:
    """The figures of one run, printed as they come and written as one JSON record at the end.

    ``table`` prints a table and keeps it (cells: text or numbers, rounded as they should be
    shown); ``note`` prints a line and keeps it; ``write`` writes the record (unless the command
    had ``--no-record``).
    """

    def __init__(self, script: str, doc: str | None, args: argparse.Namespace | None) -> None:
        self.name = Path(script).stem
        self.enabled = not getattr(args, "no_record", False)
        purpose = " ".join((doc or "").strip().split("\n\n")[0].split())
        arguments = {
            k: v for k, v in vars(args or argparse.Namespace()).items() if k != "no_record"
        }
        self.data: dict[str, Any] = {
            "script": f"benchmarks/{self.name}.py",
            "purpose": purpose,
            "source": "measured",
            "command": command_line(sys.argv),
            "arguments": {k: _plain(v) for k, v in arguments.items()},
            "date": _today(),
            "commit": commit(),
            "machine": machine(),
            "threads": {k: os.environ.get(k) for k in THREAD_VARIABLES},
            "load_average": {"start": _load()},
            "tables": [],
            "notes": [],
        }

    def table(
        self, title: str, columns: Sequence[str], rows: Sequence[Sequence[Cell]], show: bool = True
    ) -> None:
        """Keep a table (and print it as Markdown, unless ``show`` is false)."""
        kept = {"title": title, "columns": list(columns), "rows": [list(r) for r in rows]}
        self.data["tables"].append(kept)
        if show:
            print("\n" + "\n".join(markdown_table(kept)), flush=True)

    def note(self, text: str) -> None:
        """Keep a line of figures that is not a table, and print it."""
        self.data["notes"].append(text)
        print(text, flush=True)

    def write(self, folder: Path = RECORDS) -> Path | None:
        """Write ``<folder>/<script>.json`` atomically; its path (``None`` with ``--no-record``)."""
        if not self.enabled:
            return None
        from gpnav.atomic import write_json

        self.data["load_average"]["end"] = _load()
        path = Path(folder) / f"{self.name}.json"
        write_json(path, self.data)
        print(f"\nrecord: {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}")
        return path


def _plain(value: Any) -> Any:
    """An argument's value as JSON holds it."""
    if isinstance(value, str | int | float | bool) or value is None:
        return value
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return str(value)


def _decimals(value: Cell) -> int:
    if not isinstance(value, float) or not value == value or value in (float("inf"), -float("inf")):
        return 0
    text = repr(value)
    return len(text.split(".")[1]) if "." in text and "e" not in text else 0


def cell_text(value: Cell, decimals: int = 0) -> str:
    """A table cell as printed: numbers as kept (the scripts round them), floats with at least
    ``decimals`` decimals, thousands separated, ``None`` as '-'."""
    if value is None:
        return "-"
    if isinstance(value, bool) or isinstance(value, str):
        return str(value)
    if isinstance(value, int):
        return f"{value:,}"
    if value != value or value in (float("inf"), -float("inf")):
        return str(value)
    return f"{value:,.{max(decimals, _decimals(value))}f}"


def markdown_table(table: dict[str, Any]) -> list[str]:
    """A kept table's lines: its title in bold, then a Markdown table whose float columns show
    one number of decimals (the most any of their cells has)."""
    rows = table["rows"]
    decimals = [
        max((_decimals(row[k]) for row in rows if k < len(row)), default=0)
        for k in range(len(table["columns"]))
    ]
    lines = [f"**{table['title']}**", ""] if table.get("title") else []
    lines.append("| " + " | ".join(table["columns"]) + " |")
    lines.append("|" + " --- |" * len(table["columns"]))
    lines += [
        "| " + " | ".join(cell_text(c, decimals[k]) for k, c in enumerate(row)) + " |"
        for row in rows
    ]
    return lines


pin_threads()
