"""A frame step as a chain of small stages on named layers, as grid_map's filter chains.

A ``Frame`` holds one frame's named entries on one ``GridGeometry``: its layers (H x W arrays
on the geometry) and its other products (points, the fitted hyperparameters), beside its
context (configuration, model, memory, pose). A ``Stage`` is a plain function of the frame
that reads named entries and writes its own; ``run_chain`` runs a list of stages in order,
checks that what each reads is there and that it wrote what it declares (and nothing else),
and times each. An entry may be None: "none this frame" (no sight lines without a scan). The
list of stages is the map's documentation: ``describe_chain`` renders it.
"""

from __future__ import annotations

import textwrap
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from gpnav.grid import GridGeometry

if TYPE_CHECKING:
    from gpnav.config import GpnavConfig
    from gpnav.mapping.memory import PointMemory
    from gpnav.mapping.sgp import SGPElevationMap


@dataclass
class Frame:
    """One frame's named entries on ``geometry`` and the context its stages read."""

    cfg: GpnavConfig
    geometry: GridGeometry
    model: SGPElevationMap
    memory: PointMemory | None = None
    pose: np.ndarray | None = None  # (x, y, z, roll, pitch, yaw) in the fixed frame
    stamp_ns: int = 0
    frame_index: int = 0
    named: dict[str, Any] = field(default_factory=dict)
    times_s: dict[str, float] = field(default_factory=dict)  # seconds per stage

    def __getitem__(self, name: str) -> Any:
        return self.named[name]

    def __setitem__(self, name: str, value: Any) -> None:
        self.named[name] = value


@dataclass(frozen=True)
class Stage:
    """A step of a chain: ``run(frame)`` reads the entries ``reads`` and writes ``writes``; its
    time counts to ``timing``, an entry of ``LocalMap.timings_s`` (None: the total only)."""

    run: Callable[[Frame], None]
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    timing: str | None = None

    @property
    def name(self) -> str:
        return self.run.__name__

    @property
    def summary(self) -> str:
        """The first line of the stage's docstring."""
        return (self.run.__doc__ or "").strip().split("\n")[0]

    def __call__(self, frame: Frame) -> None:
        self.run(frame)


def stage(
    reads: tuple[str, ...] = (), writes: tuple[str, ...] = (), timing: str | None = None
) -> Callable[[Callable[[Frame], None]], Stage]:
    """Declare a function of the frame a ``Stage`` that reads ``reads`` and writes ``writes``."""

    def declare(run: Callable[[Frame], None]) -> Stage:
        return Stage(run, tuple(reads), tuple(writes), timing)

    return declare


def run_chain(stages: Sequence[Stage], frame: Frame) -> None:
    """Run ``stages`` on ``frame`` in order, timing each into ``frame.times_s``; ValueError when
    a stage reads an entry that is not there, or writes other entries than it declares."""
    for step in stages:
        missing = [name for name in step.reads if name not in frame.named]
        if missing:
            raise ValueError(f"stage {step.name} reads {', '.join(missing)}: not in the frame")
        before = set(frame.named)
        started = time.perf_counter()
        step.run(frame)
        frame.times_s[step.name] = time.perf_counter() - started
        unwritten = [name for name in step.writes if name not in frame.named]
        undeclared = sorted(set(frame.named) - before - set(step.writes))
        if unwritten or undeclared:
            raise ValueError(
                f"stage {step.name} did not write {unwritten} or wrote undeclared {undeclared}"
            )


def chain_timings(stages: Sequence[Stage], frame: Frame) -> dict[str, float]:
    """Seconds per ``timing`` entry: the sum of the times of its stages that ran on ``frame``."""
    out: dict[str, float] = {}
    for step in stages:
        if step.timing is not None and step.name in frame.times_s:
            out[step.timing] = out.get(step.timing, 0.0) + frame.times_s[step.name]
    return out


def describe_chain(stages: Sequence[Stage]) -> str:
    """The chain as text, two lines a stage: its number, name and summary; what it reads and
    writes, and the ``timings_s`` entry its time counts to."""
    column = max(len(step.name) for step in stages) + 2
    lines = []
    for number, step in enumerate(stages, 1):
        lines.append(f"{number:2d}. {step.name:<{column}}{step.summary}")
        timing = f" ({step.timing})" if step.timing else ""
        flow = f"{' '.join(step.reads) or '-'} -> {' '.join(step.writes) or '-'}{timing}"
        lines += textwrap.wrap(
            flow, 96, initial_indent=" " * (column + 4), subsequent_indent=" " * (column + 6)
        )
    return "\n".join(lines)
