"""The CSV tables of run folders: ``trials.csv`` (one row a trial, ``FIRST_COLUMNS`` first, sorted
by trial) and ``sweep.csv``, cells written by ``format_cell`` and read back by ``parse_cell``."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.atomic import write_text
from gpnav.errors import InputError
from gpnav.evaluation.sweep import SWEEP_COLUMNS

FIRST_COLUMNS = (
    "trial",
    "seed",
    "success",
    "end_reason",
    "time_s",
    "v_avg",
    "path_length",
    "max_roll",
    "max_pitch",
    "replans",
)


def format_cell(value: Any) -> str:
    """A value as a trials.csv cell (bools as True/False, floats by repr)."""
    if isinstance(value, bool | np.bool_):
        return str(bool(value))
    if isinstance(value, float | np.floating):
        return repr(float(value))
    return str(value)


def parse_cell(text: str) -> Any:
    """A CSV cell as bool, int, float (NaN for 'nan') or the text itself."""
    s = text.strip()
    low = s.lower()
    if low in ("true", "false"):
        return low == "true"
    for cast in (int, float):
        try:
            return cast(s)
        except ValueError:
            pass
    return s


def read_trials_csv(path: Path) -> list[dict[str, Any]]:
    """Rows of a ``trials.csv`` with parsed cells ([] when there is none); ``InputError`` for a
    file that is unreadable or has no ``trial`` column of whole numbers."""
    path = Path(path)
    if not path.is_file():
        return []
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = [{k: parse_cell(v or "") for k, v in row.items() if k} for row in reader]
            columns = reader.fieldnames or []
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise InputError(f"unreadable CSV ({type(exc).__name__})", path) from exc
    if "trial" not in columns or not all(isinstance(r.get("trial"), int) for r in rows):
        raise InputError("not a gpnav trials.csv (no 'trial' column of whole numbers)", path)
    return rows


def write_trials_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    """All rows, sorted by trial, FIRST_COLUMNS first."""
    rows = sorted(rows, key=lambda r: int(r["trial"]))
    keys = list(FIRST_COLUMNS) + [k for k in rows[0] if k not in FIRST_COLUMNS] if rows else []
    write_csv(path, keys, rows)


def write_csv(path: Path, keys: list[str], rows: list[dict[str, Any]]) -> None:
    """``rows`` under the header ``keys`` (cells by ``format_cell``), written atomically."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=keys, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: format_cell(r.get(k, "")) for k in keys})
    write_text(path, buf.getvalue())


def read_sweep_csv(path: Path) -> tuple[list[str], list[dict[str, Any]]]:
    """The grid's keys and the rows of a ``sweep.csv``; ``InputError`` for a foreign file."""
    try:
        with open(path, newline="") as f:
            reader = csv.DictReader(f)
            rows = [{k: parse_cell(v or "") for k, v in r.items() if k} for r in reader]
            columns = list(reader.fieldnames or [])
    except (OSError, csv.Error, UnicodeDecodeError) as exc:
        raise InputError(f"unreadable CSV ({type(exc).__name__})", path) from exc
    if columns[-len(SWEEP_COLUMNS) :] != list(SWEEP_COLUMNS):
        raise InputError("not a gpnav sweep.csv (its last columns are not the sweep's)", path)
    return columns[: -len(SWEEP_COLUMNS)], rows
