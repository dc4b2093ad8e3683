"""The range of a numeric setting (``Limit``) and the field that carries it (``number``).

``number`` keeps the ``Limit`` in the dataclass field's metadata, where
``gpnav.config.load.validate`` checks a value against it and ``gpnav.config.reference`` writes it
into docs/configuration.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Limit:
    """The allowed range of one numeric setting: ``low`` <(=) value <= ``high``."""

    low: float
    high: float
    low_open: bool = False  # True: the value must be strictly above ``low``

    def describe(self) -> str:
        return f"{'>' if self.low_open else '>='} {_num(self.low)} and <= {_num(self.high)}"

    def holds(self, value: float) -> bool:
        if isinstance(value, float) and not math.isfinite(value):
            return False
        above = value > self.low if self.low_open else value >= self.low
        return above and value <= self.high


def _num(value: float) -> str:
    return str(int(value)) if float(value).is_integer() and abs(value) < 1e15 else f"{value:.6g}"


def positive(high: float) -> Limit:
    """Above 0, at most ``high``."""
    return Limit(0.0, high, low_open=True)


def nonneg(high: float) -> Limit:
    """0 to ``high``."""
    return Limit(0.0, high)


PI = math.pi
MAX_SEED = 2**32 - 1  # numpy's seed range


def number(default: float, limit: Limit) -> Any:
    """A numeric field: its default and the range a value must lie in."""
    return field(default=default, metadata={"limit": limit})
