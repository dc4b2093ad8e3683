"""The folder mosaic (`gpnav mosaic`): every frame of a map folder fused into one world-frame map
(``gpnav.mapping.mosaic.fuse_maps``), written as ``mosaic.npz`` and ``mosaic.png``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gpnav.errors import InputError
from gpnav.mapping.local_map import LocalMap
from gpnav.mapping.mosaic import Mosaic, fuse_maps
from gpnav.runs.folder import RunFolder


@dataclass
class MosaicResult:
    """What ``mosaic_folder`` wrote."""

    mosaic: Mosaic
    out_dir: Path
    npz: Path
    png: Path | None


def frame_files(map_dir: str | Path) -> list[Path]:
    """``map_dir/frames/frame_*.npz`` in frame order; ``InputError`` when there are none."""
    folder = RunFolder(map_dir)
    if not folder.path.is_dir():
        raise InputError("no such map folder", folder.path)
    files = folder.frames.files()
    if not files:
        raise InputError("no map frames (frames/frame_*.npz) in this folder", folder.path)
    return files


def mosaic_folder(
    map_dir: str | Path,
    out_dir: str | Path | None = None,
    resolution_m: float | None = None,
    figure: bool = True,
) -> MosaicResult:
    """Fuse every frame of the ``gpnav map`` folder ``map_dir`` and write ``mosaic.npz`` (and
    ``mosaic.png`` with ``figure``) into ``out_dir`` (default ``map_dir/mosaic``).

    ``InputError`` for a folder without frames or a frame without a pose."""
    files = frame_files(map_dir)
    maps = []
    for f in files:
        m = LocalMap.load(f)
        if m.pose is None:
            raise InputError("frame has no pose; a mosaic needs the pose of every frame", f)
        maps.append(m)
    mosaic = fuse_maps(maps, resolution_m)
    out = RunFolder(out_dir if out_dir is not None else RunFolder(map_dir).mosaic_dir)
    mosaic.save(out.mosaic_npz)
    png = None
    if figure:
        from gpnav.figures.mosaic_figure import write_mosaic_figure

        png = write_mosaic_figure(out.mosaic_png, mosaic)
    return MosaicResult(mosaic, out.path, out.mosaic_npz, png)
