"""Run folders into one ROS2 bag (`gpnav export`): each folder's files by kind, found by its
layout (``gpnav.runs.folder``), handed to ``gpnav.export.bag.export_bag``."""

from __future__ import annotations

from pathlib import Path

from gpnav.errors import InputError
from gpnav.export.bag import ExportFolder, ExportResult, export_bag
from gpnav.runs.folder import RunFolder


def export_folder(path: str | Path) -> ExportFolder:
    """What the folder at ``path`` holds for a bag; ``InputError`` for a missing folder or one
    with nothing to export."""
    folder = RunFolder(path)
    if not folder.path.is_dir():
        raise InputError("no such folder", folder.path)
    contents = ExportFolder(
        folder.path,
        frames=folder.frames.by_index(),
        plans=folder.plans.by_index(),
        mosaic=folder.mosaic_npz if folder.mosaic_npz.is_file() else None,
        plan=folder.plan_json if folder.plan_json.is_file() else None,
        trajectories=folder.trajectories(),
    )
    if contents.empty:
        raise InputError(
            "nothing to export (no frames/, mosaic.npz, plan.json, plans/ or trajectories/)",
            folder.path,
        )
    return contents


def export_runs(
    run_dirs: list[str | Path],
    out_dir: str | Path,
    frame_id: str = "gpnav_map",
    world_frame: str = "world",
) -> ExportResult:
    """Write the folders ``run_dirs`` (of gpnav map, mosaic, plan or trial) into the ROS2 MCAP
    bag folder ``out_dir`` (``export_bag``)."""
    folders = [export_folder(p) for p in run_dirs]
    return export_bag(folders, out_dir, frame_id=frame_id, world_frame=world_frame)
