"""A map run's frames scored against the true surface (`gpnav map --terrain`), as they are written.

Each posed frame gets ``gpnav.evaluation.map_truth.score_frame``'s scores, computed on the values
its file holds (float32 layers), so they equal the scores of the frame read back. The map
summary's ``truth`` entry holds the terrain, each frame's scores, their medians and the frames
that could not be scored (no pose); frames of the folder that this run did not write (mapped by an
earlier run) are read from their files.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gpnav.evaluation.map_truth import score_frame
from gpnav.mapping.local_map import LocalMap
from gpnav.runs.folder import RunFolder
from gpnav.simulation.terrain import Terrain


class FrameScores:
    """The scores of a map run's frames against ``terrain`` (named ``source`` in the summary)."""

    def __init__(self, terrain: Terrain, source: str | None = None) -> None:
        self.terrain = terrain
        self.source = source
        self.frames: dict[int, dict[str, float | int] | None] = {}  # None: the frame has no pose

    def add(self, index: int, saved: LocalMap) -> None:
        """Score frame ``index`` on its map as its file holds it (``LocalMap.as_saved``)."""
        self.frames[index] = None if saved.pose is None else score_frame(saved, self.terrain)

    def entry(self, folder: RunFolder) -> dict[str, Any] | None:
        """The summary's ``truth`` entry over every frame file of ``folder`` (those not scored
        yet are read); None when no frame has a pose."""
        for index, path in folder.frames.by_index().items():
            if index not in self.frames:
                self.add(index, LocalMap.load(path))
        ordered = {k: self.frames[k] for k in sorted(self.frames)}
        frames = {str(k): s for k, s in ordered.items() if s is not None}
        if not frames:
            return None
        return _json_safe(
            {
                "terrain": self.source or self.terrain.name,
                "frames": frames,
                "frames_without_pose": [k for k, s in ordered.items() if s is None],
                "median_rmse_m": _median([float(s["rmse_m"]) for s in frames.values()]),
                "median_rmse_all_m": _median([float(s["rmse_all_m"]) for s in frames.values()]),
                "median_coverage_2sigma": _median(
                    [float(s["coverage_2sigma"]) for s in frames.values()]
                ),
            }
        )


def _median(values: list[float]) -> float | None:
    finite = [v for v in values if math.isfinite(v)]
    return float(np.median(finite)) if finite else None


def _json_safe(obj: Any) -> Any:
    """NaN -> None, so summary.json stays strict JSON."""
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_json_safe(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
