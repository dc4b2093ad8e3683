"""What every reader of scan inputs gives: a ``ScanSource``, a finite, re-iterable sequence of
``Scan``s (``gpnav.ingest.sources.open_source`` picks the reader)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from gpnav.ingest.scan import Scan


class ScanSource:
    """A finite, re-iterable sequence of scans from one input.

    ``count`` is the number of frames; ``attitude_source`` says where roll and pitch come from
    (``"imu:/imu/data"``, ``"imu-gravity:/imu/data"``, ``"odometry:/odom"``,
    ``"tf:odom->velodyne"``, ``"file"`` or ``"none"``).
    """

    path: Path
    kind: str
    count: int
    attitude_source: str

    def scans(self, frames: range | None = None) -> Iterator[Scan]:
        """The scans in input order (``Scan.index`` = frame index), only ``frames`` if given."""
        raise NotImplementedError

    def describe(self) -> dict[str, Any]:
        """What the input holds and what gpnav uses from it, for ``gpnav info``."""
        raise NotImplementedError


def wanted(index: int, frames: range | None) -> bool:
    return frames is None or index in frames
