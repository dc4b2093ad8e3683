"""`gpnav plan` end to end through the real CLI (typer's CliRunner on gpnav_cli.main.app)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from planning_helpers import make_map
from typer.testing import CliRunner

from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav_cli.main import app

runner = CliRunner()


def boxed_tau() -> np.ndarray:
    tau = np.zeros((50, 50))
    tau[15:35, 15:35] = 1.0
    tau[18:32, 18:32] = 0.0
    return tau


def write_map_folder(folder, maps) -> None:
    for i, m in enumerate(maps):
        m.frame_index = i
        m.save(folder / "frames" / f"frame_{i:06d}.npz")
    (folder / "summary.json").write_text(json.dumps({"frame_count": len(maps)}))


def test_boxed_robot_exits_1_and_says_so(tmp_path) -> None:
    make_map(boxed_tau()).save(tmp_path / "boxed.npz")
    out = tmp_path / "out"
    res = runner.invoke(
        app, ["plan", str(tmp_path / "boxed.npz"), "--goal", "4,3", "--out", str(out)]
    )
    assert res.exit_code == 1, res.output
    doc = json.loads((out / "plan.json").read_text())
    assert doc["status"] == "no traversable path" and doc["goal_reached"] is False
    assert doc["waypoints"] == [] and doc["frontier_nodes"] == [] and doc["subgoal"] is None
    assert doc["cost"] is None and doc["gpnav_version"] and doc["config"]["planner"]["tau_crit"]
    assert (out / "plan.png").stat().st_size > 1000


@pytest.mark.parametrize("goal", ["4", "4,nan", "a,b", "1,2,3", "inf,0"])
def test_bad_goal_exits_2(tmp_path, goal: str) -> None:
    make_map(np.zeros((20, 20))).save(tmp_path / "m.npz")
    res = runner.invoke(app, ["plan", str(tmp_path / "m.npz"), "--goal", goal])
    assert res.exit_code == 2


def test_file_that_is_no_map_exits_2(tmp_path) -> None:
    np.savez(tmp_path / "other.npz", foo=np.zeros(3))
    res = runner.invoke(app, ["plan", str(tmp_path / "other.npz"), "--goal", "1,1"])
    assert res.exit_code == 2 and "not a gpnav map" in res.output
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    assert runner.invoke(app, ["plan", str(tmp_path / "junk.npz"), "--goal", "1,1"]).exit_code == 2
    assert runner.invoke(app, ["plan", str(tmp_path / "nope.npz"), "--goal", "1,1"]).exit_code == 2


def test_newest_map_folder_world_goal_and_frame_choice(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    pose = np.array([10.0, -4.0, 2.5, 0.0, 0.0, 0.7])
    free = make_map(np.zeros((50, 50)), pose=pose)
    boxed = make_map(boxed_tau(), pose=pose)
    old, new = tmp_path / "reports" / "map-old", tmp_path / "reports" / "map-scan"
    write_map_folder(old, [boxed])
    write_map_folder(new, [boxed, free])  # default: the last frame, the free one
    os.utime(old / "summary.json", ns=(1, 1))
    goal_world = map_to_world_xy(np.array([3.0, 2.0]), pose)
    goal_arg = f"{goal_world[0]:.6f},{goal_world[1]:.6f}"

    res = runner.invoke(app, ["plan", "--goal", goal_arg, "--seed", "4", "--iterations", "500"])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "reports" / "plan-scan" / "plan.json").read_text())
    assert doc["status"] == "goal" and doc["frame"] == "world" and doc["seed"] == 4
    assert doc["iterations"] == 500 and doc["source"].endswith("frame_000001.npz")
    wp = np.array(doc["waypoints"])
    np.testing.assert_allclose(wp[0], [10.0, -4.0, 2.5], atol=1e-9)  # the robot, in the world
    np.testing.assert_allclose(wp[-1, :2], goal_world, atol=1e-5)
    np.testing.assert_allclose(world_to_map_xy(wp[-1, :2], pose), [3.0, 2.0], atol=1e-5)

    res = runner.invoke(app, ["plan", str(new), "--frame", "0", "--goal", goal_arg])
    assert res.exit_code == 1
    assert runner.invoke(app, ["plan", str(new), "--frame", "7", "--goal", "1,1"]).exit_code == 2


def test_no_map_folder_under_reports_exits_2(tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    res = runner.invoke(app, ["plan", "--goal", "1,1"])
    assert res.exit_code == 2 and "no map folder" in res.output


def test_plan_from_scan_equals_plan_from_its_saved_map(tmp_path) -> None:
    pytest.importorskip("gpnav.mapping.pipeline")
    from gpnav.config import load_config
    from gpnav.ingest.writers import write_npz_scan
    from gpnav.runs.map_run import map_input
    from gpnav.simulation.sample import sample_scans

    config = tmp_path / "fast.yaml"
    config.write_text(
        "sgp:\n  iterations: 5\n  inducing_points: 100\n  max_points: 1500\n"
        "planner:\n  tau_crit: 0.8\n"  # a crude fast fit: let the planner grow a real tree
    )
    scan_file = write_npz_scan(tmp_path / "scan.npz", sample_scans()[2])
    map_input(scan_file, tmp_path / "map-scan", load_config(config), figures=False)
    goal = ["--goal", "3.0,1.5", "--config", str(config)]
    a = runner.invoke(app, ["plan", str(scan_file), *goal, "--out", str(tmp_path / "a")])
    b = runner.invoke(
        app, ["plan", str(tmp_path / "map-scan"), *goal, "--out", str(tmp_path / "b")]
    )
    assert a.exit_code in (0, 1) and a.exit_code == b.exit_code, a.output + b.output
    da = json.loads((tmp_path / "a" / "plan.json").read_text())
    db = json.loads((tmp_path / "b" / "plan.json").read_text())
    assert da["frame"] == "world" and da["tree_size"] > 10
    for key in ("status", "waypoints", "subgoal", "frontier_nodes", "edge_nodes", "cost"):
        assert da[key] == db[key], key
