"""`gpnav plan --frames`: a plan for every frame of a map folder or scan input, end to end through
the real CLI, and the report's flip-book of such a run."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from planning_helpers import make_map
from typer.testing import CliRunner

from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav_cli.main import app

runner = CliRunner()
SAMPLE_BAG = Path(__file__).resolve().parents[2] / "data" / "sample" / "sample.bag"
# a crude, fast fit (as in test_plan_cli) and a planner that grows a real tree on it
FAST = (
    "sgp:\n  iterations: 5\n  inducing_points: 100\n  max_points: 1500\nplanner:\n  tau_crit: 0.8\n"
)


def boxed_tau() -> np.ndarray:
    tau = np.zeros((50, 50))
    tau[15:35, 15:35] = 1.0
    tau[18:32, 18:32] = 0.0
    return tau


def robot_poses(n: int) -> list[np.ndarray]:
    """A robot driving along x and turning: (x, y, z, roll, pitch, yaw)."""
    return [np.array([1.5 * k, 0.3 * k, 0.1 * k, 0.0, 0.0, 0.25 * k]) for k in range(n)]


def write_map_folder(folder: Path, boxed: set[int], n: int = 5) -> list[np.ndarray]:
    """A map folder of ``n`` posed frames, free except the ``boxed`` ones (no way out)."""
    poses = robot_poses(n)
    for k, pose in enumerate(poses):
        m = make_map(boxed_tau() if k in boxed else np.zeros((50, 50)), pose=pose)
        m.frame_index, m.stamp_ns = k, 1_000 + k
        m.save(folder / "frames" / f"frame_{k:06d}.npz")
    (folder / "summary.json").write_text(json.dumps({"frame_count": n}))
    return poses


def files_state(folder: Path) -> dict[str, tuple[int, bytes]]:
    return {
        str(p.relative_to(folder)): (p.stat().st_mtime_ns, p.read_bytes())
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_bag_is_mapped_and_planned_per_frame_with_the_goal_fixed_in_the_world(tmp_path) -> None:
    config = tmp_path / "fast.yaml"
    config.write_text(FAST)
    out = tmp_path / "map-sample"
    goal = [3.0, 2.0]
    args = ["plan", str(SAMPLE_BAG), "--goal", "3,2", "--frames", "0:4", "--config", str(config)]
    res = runner.invoke(app, [*args, "--out", str(out), "--seed", "3"])
    summary = json.loads((out / "plans" / "summary.json").read_text())
    assert res.exit_code == (1 if summary["frames_no_path"] else 0), res.output
    # the frames land where gpnav map puts them, one plan file per frame beside them
    assert sorted(p.name for p in (out / "frames").glob("*.npz")) == [
        f"frame_{k:06d}.npz" for k in range(4)
    ]
    plans = sorted((out / "plans").glob("frame_*.json"))
    assert [p.name for p in plans] == [f"frame_{k:06d}.json" for k in range(4)]
    goals_map = []
    for k, p in enumerate(plans):
        doc = json.loads(p.read_text())
        pose = np.array(doc["map_pose"])
        assert doc["frame_index"] == k and doc["stamp_ns"] == 1_700_000_000_000_000_000 + k * 10**8
        assert doc["frame"] == "world" and doc["goal"] == goal and doc["seed"] == 3
        np.testing.assert_allclose(doc["goal_map"], world_to_map_xy(np.array(goal), pose))
        np.testing.assert_allclose(map_to_world_xy(np.array(doc["goal_map"]), pose), goal)
        assert len(doc["tree_nodes"]) == doc["tree_size"] == len(doc["tree_parents"])
        if doc["status"] == "goal":
            np.testing.assert_allclose(doc["waypoints"][-1][:2], goal, atol=1e-6)
        row = summary["frames"][k]
        assert row["frame_index"] == k and row["outcome"] == doc["status"]
        assert row["tree_size"] == doc["tree_size"] and row["plan_time_s"] == doc["time_s"]
        goals_map.append(doc["goal_map"])
    # the goal moves in the map frame as the robot moves (every frame's pose differs)
    steps = np.linalg.norm(np.diff(np.array(goals_map), axis=0), axis=1)
    assert np.all(steps > 0.3), steps
    assert summary["times_s"]["plan"]["frames"] == 4 and summary["times_s"]["map"]["frames"] == 4
    assert summary["times_s"]["plan"]["p95_s"] >= summary["times_s"]["plan"]["median_s"]

    # frame K's plan, made in the one pass, equals `gpnav plan --frame K` on the saved frame
    single = runner.invoke(
        app,
        ["plan", str(out), "--frame", "1", "--goal", "3,2", "--seed", "3", "--config", str(config)]
        + ["--out", str(tmp_path / "single")],
    )
    assert single.exit_code in (0, 1), single.output
    one = json.loads((tmp_path / "single" / "plan.json").read_text())
    doc = json.loads(plans[1].read_text())
    for key in ("status", "waypoints", "subgoal", "frontier_nodes", "tree_nodes", "cost"):
        assert one[key] == doc[key], key

    # a rerun maps and plans nothing again and rewrites no plan and no frame
    before = files_state(out / "plans") | files_state(out / "frames")
    again = runner.invoke(app, [*args, "--out", str(out), "--seed", "3"])
    assert again.exit_code == res.exit_code and "0 planned, 4 already there" in again.output
    assert files_state(out / "plans") | files_state(out / "frames") == before
    # another goal refuses (exit 2, one line) unless --force
    other = runner.invoke(app, [*args, "--out", str(out), "--seed", "3", "--goal", "3,3"])
    assert other.exit_code == 2 and "different goal" in other.output


def test_frame_without_a_path_is_listed_and_exits_1_and_the_report_flips_through(
    tmp_path,
) -> None:
    folder = tmp_path / "map-run"
    poses = write_map_folder(folder, boxed={3})
    # outside the box of frame 3, where the robot is shut in; inside frame 0's map circle (4.6 m)
    goal_world = np.array([3.0, 3.5])
    goal = "3,3.5"
    res = runner.invoke(app, ["plan", str(folder), "--goal", goal, "--frames", "0:5"])
    assert res.exit_code == 1, res.output
    assert "no traversable path in frames: 3" in res.output
    summary = json.loads((folder / "plans" / "summary.json").read_text())
    assert summary["frames_no_path"] == [3] and summary["frame_count"] == 5
    assert [r["outcome"] for r in summary["frames"]].count("no traversable path") == 1
    assert {r["outcome"] for r in summary["frames"]} - {"no traversable path"} <= {
        "goal",
        "subgoal",
    }
    docs = [json.loads((folder / "plans" / f"frame_{k:06d}.json").read_text()) for k in range(5)]
    assert docs[0]["status"] == "goal" and docs[3]["status"] == "no traversable path"
    for doc, pose in zip(docs, poses, strict=True):  # fixed in the world, moving in the map
        assert doc["goal"] == [float(v) for v in goal.split(",")]
        np.testing.assert_allclose(doc["goal_map"], world_to_map_xy(goal_world, pose), atol=1e-6)

    # the same seed gives the same plans; a step selects every other frame
    other = tmp_path / "again"
    args = ["plan", str(folder), "--goal", goal, "--frames", "::2", "--out", str(other)]
    assert runner.invoke(app, [*args, "--figures"]).exit_code == 0
    assert sorted(p.name for p in (other / "plans").iterdir()) == [
        "frame_000000.json",
        "frame_000000.png",
        "frame_000002.json",
        "frame_000002.png",
        "frame_000004.json",
        "frame_000004.png",
        "summary.json",
    ]
    for k in (0, 2, 4):
        mine = json.loads((other / "plans" / f"frame_{k:06d}.json").read_text())
        for key in ("status", "waypoints", "tree_nodes", "tree_parents", "edge_nodes", "cost"):
            assert mine[key] == docs[k][key], (k, key)

    # the report of the run embeds a GIF with one image a planned frame
    from PIL import Image

    report = tmp_path / "report"
    rep = runner.invoke(app, ["report", str(folder), "--out", str(report)])
    assert rep.exit_code == 0, rep.output
    gif = report / "figures" / "flipbook_map-run.gif"
    with Image.open(gif) as im:
        assert im.format == "GIF" and im.n_frames == 5
    html = (report / "report.html").read_text()
    assert "data:image/gif;base64," in html and "Per-frame plans of map-run" in html
    assert (report / "figures" / "plan_outcomes_map-run.png").stat().st_size > 1000


@pytest.mark.parametrize(
    "extra",
    [
        ["--frames", "1:x"],
        ["--frames", "0:4:0"],
        ["--frames", "0:4", "--frame", "1"],
        ["--frames", "7:9"],
    ],
)
def test_bad_frame_selection_exits_2(tmp_path, extra: list[str]) -> None:
    write_map_folder(tmp_path / "m", boxed=set(), n=2)
    res = runner.invoke(app, ["plan", str(tmp_path / "m"), "--goal", "1,1", *extra])
    assert res.exit_code == 2, res.output


def test_frames_of_one_map_file_exits_2(tmp_path) -> None:
    write_map_folder(tmp_path / "m", boxed=set(), n=2)
    file = tmp_path / "m" / "frames" / "frame_000001.npz"
    res = runner.invoke(app, ["plan", str(file), "--goal", "1,1", "--frames", "0:2"])
    assert res.exit_code == 2 and "needs a map folder or a scan input" in res.output


def test_a_changed_configuration_refuses_unless_force(tmp_path) -> None:
    folder = tmp_path / "m"
    write_map_folder(folder, boxed=set(), n=2)
    args = ["plan", str(folder), "--goal", "2,1", "--frames", "0:2"]
    assert runner.invoke(app, [*args, "--iterations", "300"]).exit_code == 0
    res = runner.invoke(app, [*args, "--iterations", "400"])
    assert res.exit_code == 2 and "different configuration" in res.output
    assert runner.invoke(app, [*args, "--iterations", "400", "--force"]).exit_code == 0
    for k in range(2):
        doc = json.loads((folder / "plans" / f"frame_{k:06d}.json").read_text())
        assert doc["iterations"] == 400 and doc["config"]["planner"]["iterations"] == 400
