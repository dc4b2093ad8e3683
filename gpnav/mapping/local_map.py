"""The local map: named float layers on one grid geometry, saved and loaded together.

File format (``frame_NNNNNN.npz``): float32 H x W layers ``elevation``, ``variance``, ``slope``,
``flatness``, ``step_height``, ``traversability`` (and the ``OPTIONAL_LAYERS`` the map step
writes: ``negative_obstacle``, ``drop``, ``unseen``); ``origin`` (x, y of the centre of cell (0, 0)
in the levelled robot frame, m), ``resolution`` (m), ``stamp_ns``, ``frame_index``, ``pose``
(x, y, z, roll, pitch, yaw of the robot in the fixed frame; NaN when unknown), and JSON strings
``hyperparameters``, ``config``, ``timings`` (seconds per stage) and ``gpnav_version``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_npz
from gpnav.errors import InputError
from gpnav.grid import GridGeometry
from gpnav.npzfile import load_npz

LAYERS = ("elevation", "variance", "slope", "flatness", "step_height", "traversability")
# negative_obstacle: 1 where a robot would have a wheel over a drop the sensor cannot see into
# or over unseen ground; drop: 1 on the drop itself (before that widening by the robot's reach);
# unseen: 1 on blind-disc ground that no remembered scan saw (gpnav.mapping.stages)
OPTIONAL_LAYERS = ("negative_obstacle", "drop", "unseen")


class NamedLayers:
    """Layers by name on one geometry (grid_map's idea); ``sigma`` from the ``variance`` layer."""

    layers: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.layers[name]

    @property
    def sigma(self) -> np.ndarray:
        """M_sigma: the posterior standard deviation of the surface, m."""
        return np.sqrt(np.maximum(self.layers["variance"], 0.0))


@dataclass
class LocalMap(NamedLayers):
    """Layers by name on ``geometry``. Units: elevation m, variance m^2, slope and flatness rad,
    step height m, traversability in [0, 1] (1 = untraversable)."""

    geometry: GridGeometry
    layers: dict[str, np.ndarray]
    stamp_ns: int = 0
    frame_index: int = 0
    pose: np.ndarray | None = None  # (x, y, z, roll, pitch, yaw) in the fixed frame
    hyperparameters: dict[str, float] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)  # seconds per map stage

    @property
    def sigma_crit_m(self) -> float:
        """The uncertainty mask's threshold this map was made with (the default if unrecorded)."""
        from gpnav.config import RobotProfile

        robot = self.config.get("robot", {}) if isinstance(self.config, dict) else {}
        return float(robot.get("sigma_crit_m", RobotProfile.sigma_crit_m))

    @classmethod
    def of_scan(cls, scan: Any, geometry: GridGeometry, layers: dict, **fields: Any) -> LocalMap:
        """The map of ``scan`` (its stamp and index) with ``layers`` on ``geometry``."""
        return cls(geometry, layers, stamp_ns=scan.stamp_ns, frame_index=scan.index, **fields)

    def as_saved(self) -> LocalMap:
        """This map as its file holds it (what ``load`` of ``save`` gives back): float32 layers, a
        pose only when all of it is finite."""
        pose = None if self.pose is None else np.asarray(self.pose, dtype=float)
        return LocalMap(
            geometry=self.geometry,
            layers={n: np.asarray(v, dtype=np.float32) for n, v in self.layers.items()},
            stamp_ns=self.stamp_ns,
            frame_index=self.frame_index,
            pose=pose if pose is not None and np.all(np.isfinite(pose)) else None,
            hyperparameters=self.hyperparameters,
            config=self.config,
            timings_s=self.timings_s,
        )

    def save(self, path: str | Path) -> None:
        """Write atomically as ``.npz``."""
        pose = np.full(6, np.nan) if self.pose is None else np.asarray(self.pose, float)
        write_npz(
            path,
            **{k: np.asarray(v, dtype=np.float32) for k, v in self.layers.items()},
            origin=np.asarray(self.geometry.origin_xy, dtype=np.float64),
            resolution=np.float64(self.geometry.resolution_m),
            stamp_ns=np.int64(self.stamp_ns),
            frame_index=np.int64(self.frame_index),
            pose=pose,
            hyperparameters=json.dumps(self.hyperparameters),
            config=json.dumps(self.config),
            timings=json.dumps(self.timings_s),
            gpnav_version=__version__,
        )

    @classmethod
    def load(cls, path: str | Path) -> LocalMap:
        """Read a file written by ``save``; anything else (or a damaged file) is an
        ``InputError`` naming the file and the problem."""
        path = Path(path)
        if not path.is_file():
            raise InputError("no such file", path)
        data = load_npz(path)
        missing = [k for k in (*LAYERS, "origin", "resolution") if k not in data]
        if missing:
            raise InputError(f"not a gpnav map file (missing {', '.join(missing)})", path)
        layers = {k: data[k] for k in (*LAYERS, *OPTIONAL_LAYERS) if k in data}
        shape = layers["elevation"].shape
        if len(shape) != 2 or min(shape) < 1 or any(v.shape != shape for v in layers.values()):
            raise InputError("not a gpnav map file (layers of different shapes)", path)
        if any(v.dtype.kind != "f" for v in layers.values()):
            raise InputError("not a gpnav map file (layers that are not floats)", path)
        origin = _numbers(data["origin"], "origin", 2, path)
        resolution = float(_numbers(data["resolution"], "resolution", 1, path)[0])
        if resolution <= 0:
            raise InputError(f"not a gpnav map file (resolution {resolution:g} m)", path)
        geometry = GridGeometry((int(shape[0]), int(shape[1])), tuple(origin), resolution)
        pose = data.get("pose")
        if pose is not None:
            pose = _numbers(pose, "pose", 6, path, finite=False)
        pose = None if pose is None or not np.all(np.isfinite(pose)) else pose

        def _json(key: str) -> dict:
            if key not in data:
                return {}
            try:
                value = json.loads(str(data[key].reshape(-1)[0]) if data[key].size else "")
            except ValueError as exc:
                raise InputError(f"not a gpnav map file ({key}: {exc})", path) from None
            if not isinstance(value, dict):
                raise InputError(f"not a gpnav map file ({key} is not a table)", path)
            return value

        def _int(key: str) -> int:  # stamps in ns need all 64 bits: no float on the way
            if key not in data:
                return 0
            value = data[key]
            if value.dtype.kind not in "iu" or value.size != 1:
                raise InputError(f"not a gpnav map file ({key}: {value.dtype} {value.shape})", path)
            return int(value.reshape(-1)[0])

        return cls(
            geometry=geometry,
            layers=layers,
            stamp_ns=_int("stamp_ns"),
            frame_index=_int("frame_index"),
            pose=pose,
            hyperparameters=_json("hyperparameters"),
            config=_json("config"),
            timings_s=_json("timings"),
        )


def _numbers(array: np.ndarray, key: str, size: int, path: Path, finite: bool = True) -> np.ndarray:
    if array.dtype.kind not in "iuf" or array.size != size:
        raise InputError(f"not a gpnav map file ({key}: {array.dtype} {array.shape})", path)
    values = array.astype(np.float64).reshape(-1)
    if finite and not np.isfinite(values).all():
        raise InputError(f"not a gpnav map file ({key} is not finite)", path)
    return values
