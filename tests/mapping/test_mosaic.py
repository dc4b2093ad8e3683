"""`gpnav mosaic`: posed frames fused into one world-frame map by inverse-variance weights."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from gpnav.config import GpnavConfig
from gpnav.export.messages import from_grid_map_order
from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.mapping.local_map import LAYERS, LocalMap
from gpnav.mapping.mosaic import Mosaic, fuse_maps
from gpnav.runs.export import export_runs
from gpnav.runs.map_run import map_input
from gpnav.runs.mosaic import mosaic_folder
from gpnav.simulation.sample import sample_height
from gpnav_cli.main import app

SAMPLE_NPZ = Path(__file__).resolve().parents[2] / "data" / "sample" / "npz"
runner = CliRunner()


@pytest.fixture(scope="module")
def sample_map_dir(tmp_path_factory) -> Path:
    """The four posed sample frames through the real `gpnav map` pipeline."""
    import torch

    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("map-sample")
    map_input(SAMPLE_NPZ, out, GpnavConfig(), figures=False)
    return out


def test_mosaic_of_the_sample_sequence_matches_the_terrain(sample_map_dir, tmp_path) -> None:
    result = mosaic_folder(sample_map_dir, tmp_path / "mosaic")
    m = Mosaic.load(result.npz)
    assert result.png is not None and result.png.stat().st_size > 10_000
    assert m.frames == [0, 1, 2, 3] and m.geometry.resolution_m == pytest.approx(0.2)
    xs, ys = m.geometry.cell_centres()
    error = m["elevation"] - sample_height(xs, ys)
    well = (m.count >= 2) & (m.sigma <= 0.05)
    assert well.sum() > 1500
    assert np.sqrt(np.mean(error[well] ** 2)) < 0.05
    assert np.isnan(m["elevation"][m.count == 0]).all() and (m.count == 0).any()
    assert m.count.max() == 4


def plane(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.3 * x - 0.2 * y + 1.0


def frame_of(height, pose, variance: float, bias_m: float = 0.0, index: int = 0) -> LocalMap:
    """A local map whose elevation is ``height`` under each cell (+ bias), levelled sensor frame."""
    geometry = GridGeometry.centred(4.0, 3.0, 0.2)  # 15 x 20 cells, asymmetric
    xs, ys = geometry.cell_centres()
    world = map_to_world_xy(np.stack([xs, ys], axis=-1), pose)
    elevation = height(world[..., 0], world[..., 1]) - pose[2] + bias_m
    layers = {name: np.zeros(geometry.shape) for name in LAYERS}
    layers["elevation"] = elevation
    layers["variance"] = np.full(geometry.shape, variance)
    layers["traversability"] = np.full(geometry.shape, 0.2 if bias_m == 0 else 0.8)
    return LocalMap(geometry, layers, stamp_ns=index, frame_index=index, pose=np.asarray(pose))


def test_frames_from_turned_poses_fuse_onto_the_world_surface() -> None:
    poses = [np.array([1.0, 2.0, 1.5, 0.0, 0.0, 0.6]), np.array([2.0, 1.5, 1.7, 0.0, 0.0, -1.1])]
    m = fuse_maps([frame_of(plane, p, 0.001, index=i) for i, p in enumerate(poses)], 0.1)
    xs, ys = m.geometry.cell_centres()
    seen = m.count > 0
    np.testing.assert_allclose(m["elevation"][seen], plane(xs, ys)[seen], atol=1e-9)
    assert (m.count == 2).sum() > 200 and (m.count == 1).sum() > 200
    np.testing.assert_allclose(m["variance"][m.count == 2], 0.0005)


def test_a_well_seen_cell_is_not_blurred_by_a_worse_view() -> None:
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.3])
    good = frame_of(plane, pose, variance=1e-4, index=0)
    bad = frame_of(plane, pose + [1.0, 0, 0, 0, 0, 0], variance=0.04, bias_m=0.5, index=1)
    m = fuse_maps([good, bad])
    xs, ys = m.geometry.cell_centres()
    error = m["elevation"] - plane(xs, ys)
    both, bad_only = m.count == 2, (m.count == 1) & (np.abs(error) > 0.4)
    assert both.sum() > 100 and bad_only.sum() > 10
    # weights 1/1e-4 : 1/0.04 = 400 : 1, so the 0.5 m bias moves the fused height by 1.2 mm
    # (a plain average would move it by 0.25 m)
    assert np.abs(error[both]).max() < 0.002
    assert np.abs(m["traversability"][both] - 0.2).max() < 0.002
    np.testing.assert_allclose(error[bad_only], 0.5, atol=1e-9)  # where only the bad view sees
    assert (m["variance"][both] < 1e-4).all()
    # sigma 0.2 > sigma_crit 0.15 where only the bad view sees: masked, tau = 1
    np.testing.assert_array_equal(m["traversability"][bad_only], 1.0)


def test_export_of_a_mosaic_folder_is_in_the_world_frame(tmp_path) -> None:
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.3])
    maps = [frame_of(plane, pose, 0.001, index=3), frame_of(plane, pose + [2, 1, 0, 0, 0, 0], 0.01)]
    fuse_maps(maps).save(tmp_path / "mosaic" / "mosaic.npz")
    m = Mosaic.load(tmp_path / "mosaic" / "mosaic.npz")
    export_runs([tmp_path / "mosaic"], tmp_path / "bag")
    with AnyReader([tmp_path / "bag"]) as reader:
        [(con, stamp, raw)] = [
            x for x in reader.messages() if x[0].topic == "/gpnav/mosaic/grid_map"
        ]
        msg = reader.deserialize(raw, con.msgtype)
    assert msg.header.frame_id == "world" and stamp == 3
    assert list(msg.layers) == ["elevation", "variance", "traversability"]
    got = from_grid_map_order(msg.data[0].data, m.geometry.shape)
    np.testing.assert_array_equal(got, m["elevation"].astype(np.float32))  # NaN where unseen
    centre_x = m.geometry.origin_xy[0] + (m.geometry.width - 1) / 2 * m.geometry.resolution_m
    assert msg.info.pose.position.x == pytest.approx(centre_x)


def one_line(output: str) -> str:
    lines = [line for line in output.splitlines() if line.strip()]
    assert len(lines) == 1, output
    return lines[0]


def test_cli_mosaic_writes_npz_and_png(sample_map_dir, tmp_path) -> None:
    res = runner.invoke(
        app, ["mosaic", str(sample_map_dir), "--out", str(tmp_path / "m"), "--resolution", "0.25"]
    )
    assert res.exit_code == 0, res.output
    m = Mosaic.load(tmp_path / "m" / "mosaic.npz")
    assert m.geometry.resolution_m == 0.25 and (tmp_path / "m" / "mosaic.png").is_file()


def test_a_frame_without_a_pose_exits_2_with_one_line(tmp_path) -> None:
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.3])
    frame_of(plane, pose, 0.001, index=0).save(tmp_path / "run" / "frames" / "frame_000000.npz")
    unposed = frame_of(plane, pose, 0.001, index=1)
    unposed.pose = None
    unposed.save(tmp_path / "run" / "frames" / "frame_000001.npz")
    res = runner.invoke(app, ["mosaic", str(tmp_path / "run")])
    assert res.exit_code == 2
    assert "frame_000001.npz: frame has no pose" in one_line(res.output)
    assert not (tmp_path / "run" / "mosaic").exists()


def test_empty_folder_and_unwritable_out_exit_2_with_one_line(tmp_path) -> None:
    (tmp_path / "empty").mkdir()
    res = runner.invoke(app, ["mosaic", str(tmp_path / "empty")])
    assert res.exit_code == 2 and "no map frames" in one_line(res.output)
    pose = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.3])
    frame_of(plane, pose, 0.001).save(tmp_path / "run" / "frames" / "frame_000000.npz")
    blocker = tmp_path / "file"
    blocker.write_text("x")
    res = runner.invoke(app, ["mosaic", str(tmp_path / "run"), "--out", str(blocker / "m")])
    assert res.exit_code == 2 and str(blocker) in one_line(res.output)
    res = runner.invoke(app, ["mosaic", str(tmp_path / "run"), "--resolution", "0"])
    assert res.exit_code == 2 and "resolution must be positive" in one_line(res.output)


def test_real_map_plan_and_mosaic_folders_export_together(sample_map_dir, tmp_path) -> None:
    from gpnav.runs.plans import plan_input

    cfg = GpnavConfig()
    plan = plan_input(sample_map_dir, (3.0, 2.0), cfg, out_dir=tmp_path / "plan", seed=0)
    mosaic_folder(sample_map_dir, tmp_path / "mosaic", figure=False)
    result = export_runs([sample_map_dir, tmp_path / "plan", tmp_path / "mosaic"], tmp_path / "bag")
    name = result.runs[0].resolve().name.replace("-", "_")
    assert result.topics[f"/gpnav/{name}/grid_map"] == 4 and result.notes == []
    frames = sorted((sample_map_dir / "frames").glob("*.npz"))
    with AnyReader([tmp_path / "bag"]) as reader:
        msgs = [(c.topic, s, reader.deserialize(r, c.msgtype)) for c, s, r in reader.messages()]
    grid_maps = [(s, m) for t, s, m in msgs if t == f"/gpnav/{name}/grid_map"]
    for (stamp, msg), f in zip(grid_maps, frames, strict=True):
        local_map = LocalMap.load(f)
        assert stamp == local_map.stamp_ns
        for k, layer in enumerate(LAYERS):
            got = from_grid_map_order(msg.data[k].data, local_map.geometry.shape)
            np.testing.assert_array_equal(got, local_map[layer])
    [(stamp, path)] = [(s, m) for t, s, m in msgs if t == "/gpnav/plan/plan"]
    assert stamp == LocalMap.load(frames[-1]).stamp_ns  # planned on the last frame
    got = [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses]
    assert got == json.loads(plan.plan_json.read_text())["waypoints"] and len(got) >= 2
    assert [m.header.frame_id for t, _, m in msgs if t == "/gpnav/mosaic/grid_map"] == ["world"]
