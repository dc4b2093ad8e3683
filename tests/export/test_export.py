"""`gpnav export`: folders written by gpnav's own writers, exported, read back with rosbags'
AnyReader and the `mcap` package's ROS2 decoder, and checked cell by cell against the files.

Orientation is checked on asymmetric maps (7 x 11 cells, values that differ everywhere) by
placing every decoded value where each message's own convention puts it, not by inverting the
writer's reshaping."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.highlevel import AnyReader
from typer.testing import CliRunner

from gpnav.atomic import write_json, write_npz
from gpnav.evaluation.baselines import path_plan
from gpnav.grid import GridGeometry, map_to_world_xy
from gpnav.mapping.local_map import LAYERS, LocalMap
from gpnav.planning.document import plan_document
from gpnav.runs.export import export_runs
from gpnav.runs.folder import RunFolder
from gpnav.runs.plans import write_plan
from gpnav_cli.main import app

runner = CliRunner()
SIGMA_CRIT = 0.15
H, W, RES = 7, 11, 0.2
STAMP0 = 1_700_000_000_000_000_000
POSES = [
    np.array([1.0, -2.0, 0.5, 0.05, -0.1, 0.7]),
    np.array([1.8, -1.5, 0.6, -0.02, 0.08, 1.2]),
    None,  # a frame without a pose: exported in the map frame, with no tf
]


def make_frame(index: int, pose: np.ndarray | None) -> LocalMap:
    rng = np.random.default_rng(index)
    geometry = GridGeometry((H, W), (-(W - 1) / 2 * RES, -(H - 1) / 2 * RES), RES)
    rows, cols = np.mgrid[0:H, 0:W]
    layers = {name: rng.uniform(-1, 1, (H, W)) + k for k, name in enumerate(LAYERS)}
    layers["elevation"] = 0.1 * cols + 0.01 * rows**2 + index  # asymmetric in x and in y
    layers["variance"] = rng.uniform(0.0, 0.05, (H, W))  # sigma up to 0.22 > sigma_crit
    tau = rng.uniform(0.0, 1.0, (H, W))
    tau[0, 0] = np.nan  # unknown
    layers["traversability"] = tau
    return LocalMap(
        geometry=geometry,
        layers=layers,
        stamp_ns=STAMP0 + index * 100_000_000,
        frame_index=index,
        pose=pose,
        config={"robot": {"sigma_crit_m": SIGMA_CRIT}},
    )


@pytest.fixture(scope="module")
def folders(tmp_path_factory) -> dict[str, Path]:
    """A map folder (3 frames, per-frame plans in plans/), a plan folder, a trial folder."""
    root = tmp_path_factory.mktemp("runs")
    map_dir = root / "map-asym"
    maps = [make_frame(i, p) for i, p in enumerate(POSES)]
    for m in maps:
        m.save(map_dir / "frames" / f"frame_{m.frame_index:06d}.npz")
    write_json(map_dir / "summary.json", {"frame_count": len(maps)})
    path_map = np.array([[0.0, 0.0, -0.5], [0.4, 0.1, -0.45], [0.8, 0.5, -0.4]])
    plan = path_plan(path_map, goal_reached=True, cost=1.0, t0=time.perf_counter(), seed=0)
    for m, frame in ((maps[1], "world"), (maps[2], "map")):  # as `gpnav plan --frames` writes
        doc = plan_document(plan, m, (1.0, 1.0), frame)
        write_json(map_dir / "plans" / f"frame_{m.frame_index:06d}.json", doc)
    plan_dir = root / "plan-asym"
    source = map_dir / "frames" / "frame_000000.npz"
    doc = plan_document(plan, maps[0], (2.0, -1.0), "world", source=str(source))
    plan_run = RunFolder(plan_dir)
    write_plan(plan_run.plan_json, doc, maps[0], plan, figure=plan_run.plan_png)
    trial_dir = root / "trial-x"
    t = np.arange(0.0, 2.0, 0.05)
    trajectory = {
        "t": t,
        "x": 0.3 * t,
        "y": 0.1 * t**2,
        "z": 0.01 * t,
        "roll": 0.02 * np.sin(t),
        "pitch": 0.03 * np.cos(t),
        "yaw": 0.2 * t,
        "v": np.full_like(t, 0.3),
        "w": np.full_like(t, 0.2),
    }
    plan_waypoints = np.array([[0, 0, 0], [1, 0, 0], [2, 1, 0], [0.5, 0.5, 0], [3, 3, 0.1]])
    plans = {
        "plan_t": np.array([0.0, 1.0]),
        "plan_status": np.array(["subgoal", "goal"]),
        "plan_offsets": np.array([0, 3]),
        "plan_waypoints": plan_waypoints,
    }
    write_npz(trial_dir / "trajectories" / "trial_004.npz", **trajectory, **plans)
    write_json(trial_dir / "summary.json", {})
    return {"map": map_dir, "plan": plan_dir, "trial": trial_dir, "root": root}


@pytest.fixture(scope="module")
def bag(folders) -> Path:
    out = folders["root"] / "bag"
    result = export_runs([folders["map"], folders["plan"], folders["trial"]], out)
    assert (out / "metadata.yaml").is_file() and result.mcap.suffix == ".mcap"
    assert result.notes == []
    return out


def read_all(bag: Path) -> dict[str, list[tuple[int, object]]]:
    by_topic: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([bag]) as reader:
        for con, stamp, raw in reader.messages():
            by_topic.setdefault(con.topic, []).append((stamp, reader.deserialize(raw, con.msgtype)))
    return by_topic


def stamp_ns(t) -> int:
    return t.sec * 1_000_000_000 + t.nanosec


def grid_map_layer_at_cells(msg, k: int) -> dict[tuple[float, float], float]:
    """Layer k of a GridMap as {(x, y) of the cell centre: value}, by grid_map's convention:
    Eigen column-major, matrix row i along -x and column j along -y from the +x, +y corner."""
    array = msg.data[k]
    assert array.layout.dim[0].label == "column_index"
    n_cols, n_rows = array.layout.dim[0].size, array.layout.dim[1].size
    info = msg.info
    r = info.resolution
    assert n_rows == round(info.length_x / r) and n_cols == round(info.length_y / r)
    out = {}
    for j in range(n_cols):
        for i in range(n_rows):
            x = info.pose.position.x + info.length_x / 2 - (i + 0.5) * r
            y = info.pose.position.y + info.length_y / 2 - (j + 0.5) * r
            out[(round(x, 6), round(y, 6))] = float(array.data[i + j * n_rows])
    return out


def value_at(m: LocalMap, name: str, x: float, y: float) -> float:
    row, col = m.geometry.world_to_cell(np.array([x, y]))
    assert 0 <= row < H and 0 <= col < W
    return float(np.float32(m[name][row, col]))


def test_every_frame_is_a_grid_map_with_the_frame_files_layers(folders, bag) -> None:
    msgs = read_all(bag)["/gpnav/map_asym/grid_map"]
    files = sorted((folders["map"] / "frames").glob("frame_*.npz"))
    assert len(msgs) == len(files) == 3
    for (stamp, msg), f in zip(msgs, files, strict=True):
        m = LocalMap.load(f)
        assert stamp == stamp_ns(msg.header.stamp) == m.stamp_ns
        assert msg.header.frame_id == "map_asym/gpnav_map"
        assert list(msg.layers) == list(LAYERS) and list(msg.basic_layers) == ["elevation"]
        for k, name in enumerate(LAYERS):
            cells = grid_map_layer_at_cells(msg, k)
            assert len(cells) == H * W
            for (x, y), v in cells.items():
                expected = value_at(m, name, x, y)
                assert v == expected or (np.isnan(v) and np.isnan(expected)), (name, x, y)


def test_foxglove_grid_places_every_field_where_its_schema_says(folders, bag) -> None:
    msgs = read_all(bag)["/gpnav/map_asym/grid"]
    for (_, msg), f in zip(msgs, sorted((folders["map"] / "frames").glob("*.npz")), strict=True):
        m = LocalMap.load(f)
        fields = {fl.name: fl for fl in msg.fields}
        assert list(fields) == list(LAYERS) and fields["elevation"].type == 7  # FLOAT32
        data = bytes(msg.data)
        assert len(data) == msg.row_stride * H and msg.column_count == W
        for name, fl in fields.items():
            for i in range(0, len(data), msg.cell_stride):
                # corner of the element nearest the origin, per foxglove_msgs/Grid
                y = msg.pose.position.y + (i // msg.row_stride) * msg.cell_size.y
                x = msg.pose.position.x + (i % msg.row_stride) // msg.cell_stride * msg.cell_size.x
                v = np.frombuffer(data, "<f4", count=1, offset=i + fl.offset)[0]
                expected = value_at(m, name, x + RES / 2, y + RES / 2)
                assert v == expected or (np.isnan(v) and np.isnan(expected))


def test_occupancy_grid_follows_tau_and_the_mask(folders, bag) -> None:
    msgs = read_all(bag)["/gpnav/map_asym/traversability"]
    for (_, msg), f in zip(msgs, sorted((folders["map"] / "frames").glob("*.npz")), strict=True):
        m = LocalMap.load(f)
        info = msg.info
        assert (info.width, info.height) == (W, H) and info.resolution == pytest.approx(RES)
        data = np.asarray(msg.data)
        seen = set()
        for idx, value in enumerate(data):
            x = info.origin.position.x + (idx % info.width + 0.5) * info.resolution
            y = info.origin.position.y + (idx // info.width + 0.5) * info.resolution
            tau = value_at(m, "traversability", x, y)
            sigma = np.sqrt(value_at(m, "variance", x, y))
            if np.isnan(tau) or sigma > SIGMA_CRIT:
                assert value == -1
                seen.add("unknown")
            else:
                assert value == round(100 * tau)
                seen.add("known")
        assert seen == {"unknown", "known"}


def test_plans_are_paths_at_their_frames_stamps(folders, bag) -> None:
    msgs = read_all(bag)
    plan_doc = json.loads((folders["plan"] / "plan.json").read_text())
    [(stamp, path)] = msgs["/gpnav/plan_asym/plan"]
    assert stamp == STAMP0  # frame 0's, found through plan.json's source
    assert path.header.frame_id == "world"
    got = [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses]
    assert got == plan_doc["waypoints"] and len(got) == 3
    per_frame = msgs["/gpnav/map_asym/plan"]
    assert [s for s, _ in per_frame] == [STAMP0 + 100_000_000, STAMP0 + 200_000_000]
    for (_, path), index in zip(per_frame, (1, 2), strict=True):
        doc = json.loads((folders["map"] / "plans" / f"frame_{index:06d}.json").read_text())
        got = [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses]
        assert got == doc["waypoints"]
        assert path.header.frame_id == (
            "world" if doc["frame"] == "world" else "map_asym/gpnav_map"
        )


def quat_rotate(q, v: np.ndarray) -> np.ndarray:
    x, y, z, w = q.x, q.y, q.z, q.w
    u = np.array([x, y, z])
    return 2 * u.dot(v) * u + (w * w - u.dot(u)) * v + 2 * w * np.cross(u, v)


def test_tf_places_the_map_frame_at_the_frames_pose(folders, bag) -> None:
    tfs = read_all(bag)["/tf"]
    map_tfs = [(s, m) for s, m in tfs if m.transforms[0].child_frame_id == "map_asym/gpnav_map"]
    assert [s for s, _ in map_tfs] == [STAMP0, STAMP0 + 100_000_000]  # the posed frames only
    point_map = np.array([1.3, -0.7, 0.25])
    for (_, msg), pose in zip(map_tfs, POSES[:2], strict=True):
        world_map, map_sensor = msg.transforms
        assert world_map.header.frame_id == "world"
        assert map_sensor.child_frame_id == "map_asym/sensor"
        t = world_map.transform.translation
        got = quat_rotate(world_map.transform.rotation, point_map) + [t.x, t.y, t.z]
        xy = map_to_world_xy(point_map[:2], pose)
        np.testing.assert_allclose(got, [xy[0], xy[1], point_map[2] + pose[2]], atol=1e-9)
        # map frame -> sensor: the sensor's roll and pitch, so world -> sensor is R(r, p, y)
        v = np.array([0.0, 0.0, 1.0])
        up = quat_rotate(
            world_map.transform.rotation, quat_rotate(map_sensor.transform.rotation, v)
        )
        roll, pitch = pose[3], pose[4]
        # R = Rz Ry Rx applied to z: (cos r sin p cos y + sin r sin y, ..., cos r cos p)
        assert up[2] == pytest.approx(np.cos(roll) * np.cos(pitch))


def test_trial_odometry_tf_and_plans(folders, bag) -> None:
    msgs = read_all(bag)
    with np.load(folders["trial"] / "trajectories" / "trial_004.npz") as npz:
        traj = {k: npz[k] for k in npz.files}
    odom = msgs["/gpnav/trial_x/trial_004/odometry"]
    assert len(odom) == len(traj["t"])
    for (stamp, msg), i in zip(odom, range(len(traj["t"])), strict=True):
        assert stamp == round(traj["t"][i] * 1e9)
        assert msg.child_frame_id == "trial_x/trial_004/base_link"
        p = msg.pose.pose.position
        assert (p.x, p.y, p.z) == pytest.approx((traj["x"][i], traj["y"][i], traj["z"][i]))
        assert msg.twist.twist.linear.x == pytest.approx(traj["v"][i])
    robot_tfs = [m for _, m in msgs["/tf"] if m.transforms[0].child_frame_id.endswith("base_link")]
    assert len(robot_tfs) == len(traj["t"])
    plans = msgs["/gpnav/trial_x/trial_004/plan"]
    assert [s for s, _ in plans] == [0, 1_000_000_000]
    got = [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in plans[1][1].poses]
    np.testing.assert_array_equal(got, traj["plan_waypoints"][3:])


def test_mcap_ros2_decoder_reads_the_embedded_definitions(folders, bag) -> None:
    mcap_reader = pytest.importorskip("mcap.reader")
    decoder = pytest.importorskip("mcap_ros2.decoder")
    f = next(bag.glob("*.mcap"))
    files = sorted((folders["map"] / "frames").glob("*.npz"))
    schemas = set()
    grid_maps = 0
    with open(f, "rb") as fh:
        reader = mcap_reader.make_reader(fh, decoder_factories=[decoder.DecoderFactory()])
        for schema, channel, _, msg in reader.iter_decoded_messages():
            schemas.add(schema.name)
            if channel.topic == "/gpnav/map_asym/grid_map":
                m = LocalMap.load(files[grid_maps])
                grid_maps += 1
                for k, name in enumerate(LAYERS):
                    for (x, y), v in grid_map_layer_at_cells(msg, k).items():
                        expected = value_at(m, name, x, y)
                        assert v == expected or (np.isnan(v) and np.isnan(expected))
            if channel.topic == "/gpnav/map_asym/grid":
                assert [fl.name for fl in msg.fields][0] == "elevation"
    assert grid_maps == 3
    assert {
        "grid_map_msgs/msg/GridMap",
        "foxglove_msgs/msg/Grid",
        "nav_msgs/msg/OccupancyGrid",
        "nav_msgs/msg/Path",
        "nav_msgs/msg/Odometry",
        "tf2_msgs/msg/TFMessage",
    } <= schemas


def test_single_folder_keeps_plain_frame_ids_and_replaces_an_old_bag(folders, tmp_path) -> None:
    out = tmp_path / "bag"
    export_runs([folders["map"]], out, frame_id="elevation_map", world_frame="odom")
    export_runs([folders["map"]], out, frame_id="elevation_map", world_frame="odom")  # replaced
    msgs = read_all(out)
    assert {m.header.frame_id for _, m in msgs["/gpnav/map_asym/grid_map"]} == {"elevation_map"}
    assert {m.transforms[0].header.frame_id for _, m in msgs["/tf"]} == {"odom"}
    assert sorted(p.name for p in out.iterdir()) == ["bag.mcap", "metadata.yaml"]
    meta = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    qos = {
        t["topic_metadata"]["name"]: t["topic_metadata"]["offered_qos_profiles"]
        for t in meta["topics_with_message_count"]
    }
    for kind in ("grid_map", "grid", "traversability"):  # latched, as a map server offers maps
        [profile] = qos[f"/gpnav/map_asym/{kind}"]
        assert profile["durability"] == "transient_local" and profile["reliability"] == "reliable"
    assert qos["/tf"] == []


def error_lines(output: str) -> list[str]:
    return [line for line in output.splitlines() if line.strip()]


def test_cli_writes_the_bag(folders, tmp_path) -> None:
    out = tmp_path / "cli-bag"
    res = runner.invoke(app, ["export", str(folders["map"]), "--out", str(out)])
    assert res.exit_code == 0, res.output
    assert "/gpnav/map_asym/grid_map: 3" in res.output
    assert (out / "metadata.yaml").is_file()


def test_empty_folder_exits_2_with_one_line(tmp_path) -> None:
    (tmp_path / "empty" / "frames").mkdir(parents=True)
    res = runner.invoke(app, ["export", str(tmp_path / "empty"), "--out", str(tmp_path / "b")])
    assert res.exit_code == 2
    [line] = error_lines(res.output)
    assert "empty: nothing to export" in line
    assert not (tmp_path / "b").exists()
    res = runner.invoke(app, ["export", str(tmp_path / "missing"), "--out", str(tmp_path / "b")])
    assert res.exit_code == 2 and len(error_lines(res.output)) == 1


def test_unwritable_out_exits_2_with_one_line_and_keeps_what_is_there(folders, tmp_path) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("keep me")
    for out in (blocker, blocker / "bag"):
        res = runner.invoke(app, ["export", str(folders["map"]), "--out", str(out)])
        assert res.exit_code == 2
        [line] = error_lines(res.output)
        assert str(blocker) in line
    assert blocker.read_text() == "keep me"
    other = tmp_path / "not-a-bag"
    (other / "sub").mkdir(parents=True)
    res = runner.invoke(app, ["export", str(folders["map"]), "--out", str(other)])
    assert res.exit_code == 2 and "holds no bag" in res.output
    assert (other / "sub").is_dir()


def test_frames_sharing_a_stamp_are_exported_with_a_note(tmp_path) -> None:
    for i in range(2):
        m = make_frame(i, POSES[0])
        m.stamp_ns = 0  # as from PCD files, which carry no stamp
        m.save(tmp_path / "run" / "frames" / f"frame_{i:06d}.npz")
    result = export_runs([tmp_path / "run"], tmp_path / "bag")
    assert result.topics["/gpnav/run/grid_map"] == 2
    [note] = result.notes
    assert "2 frames share a stamp" in note


@pytest.mark.parametrize(
    ("doc", "problem"),
    [
        ({"frame": "map", "waypoints": [[0, 0]]}, "waypoints are not a list of (x, y, z)"),
        ({"frame": "map", "waypoints": [], "map_pose": "here"}, "map_pose is not six numbers"),
        ([1, 2], "expected a JSON object"),
    ],
)
def test_a_broken_plan_json_exits_2_with_one_line(tmp_path, doc, problem) -> None:
    write_json(tmp_path / "plan" / "plan.json", doc)
    res = runner.invoke(app, ["export", str(tmp_path / "plan"), "--out", str(tmp_path / "b")])
    assert res.exit_code == 2
    [line] = error_lines(res.output)
    assert "plan.json: " + problem in line
    assert not (tmp_path / "b").exists()


def test_folders_of_the_same_name_get_their_own_topics_and_frames(tmp_path) -> None:
    for parent in ("a", "b"):
        make_frame(0, POSES[0]).save(tmp_path / parent / "map" / "frames" / "frame_000000.npz")
    result = export_runs([tmp_path / "a" / "map", tmp_path / "b" / "map"], tmp_path / "bag")
    assert result.topics["/gpnav/map/grid_map"] == result.topics["/gpnav/map_2/grid_map"] == 1
    children = {m.transforms[0].child_frame_id for _, m in read_all(tmp_path / "bag")["/tf"]}
    assert children == {"map/gpnav_map", "map_2/gpnav_map"}
