"""Closed-loop trials on a gentle terrain: outputs, determinism, resume, recording, the CLI."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from gpnav.config import GpnavConfig, TrialConfig, merge
from gpnav.evaluation.scenario import Scenario
from gpnav.evaluation.trial_record import WALL_CLOCK_KEYS
from gpnav.grid import GridGeometry
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_trials_csv, write_trials_csv
from gpnav.runs.trials import run_trials
from gpnav.simulation.localization import Localization
from gpnav.simulation.terrain import Terrain
from gpnav_cli.main import app

START, GOAL = (-3.0, -1.0), (4.0, 1.5)  # 7.4 m: beyond the 5 m half-map, so a sub-goal first


def gentle() -> Terrain:
    def fn(x, y):
        return 0.1 * np.sin(0.3 * x) * np.cos(0.25 * y) + 0.02 * x

    return Terrain.from_function(fn, GridGeometry.centred(24.0, 20.0, 0.1), "gentle")


def small_cfg() -> GpnavConfig:
    return merge(
        GpnavConfig(),
        {"lidar": {"azimuth_samples": 600}, "sgp": {"iterations": 10}, "trial": {"timeout_s": 40}},
    )


def scenario(cfg: GpnavConfig | None = None, goal_xy: tuple[float, float] = GOAL) -> Scenario:
    """The gentle terrain from START to ``goal_xy`` with ``small_cfg``."""
    cfg = cfg or small_cfg()
    return Scenario(cfg, START, goal_xy, None, gentle(), "custom", "gentle")


def _simulated(row: dict) -> dict:
    return {k: v for k, v in row.items() if k not in WALL_CLOCK_KEYS}


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("trial") / "run"
    summary = run_trials(scenario(), 2, out, seed=5)
    return out, summary


def test_short_trials_reach_the_goal_and_write_three_outputs(run_dir):
    out, run = run_dir
    rows = read_trials_csv(out / "trials.csv")
    assert [r["trial"] for r in rows] == [0, 1] and [r["seed"] for r in rows] == [5, 6]
    assert all(r["success"] and r["end_reason"] == "goal" for r in rows)
    for r in rows:
        assert r["final_goal_distance_m"] <= 0.5
        assert 6.7 < r["path_length"] < 10.0  # 7.4 m straight line, less the 0.5 m tolerance
        assert r["plans"] >= 2  # a sub-goal, then a replan
        assert 0.2 < r["v_avg"] <= 0.75
        assert r["max_roll"] < 0.3 and r["max_pitch"] < 0.3
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success_rate"] == 1.0 and summary["trials"] == 2
    assert summary["config"]["trial"]["localization"] == "gt"
    assert summary["gpnav_version"] and summary["method"] == "gp-rrt"
    assert summary["metrics"]["v_avg"]["n"] == 2
    with np.load(RunFolder(out).trajectory_path(0)) as npz:
        assert {"t", "x", "y", "z", "roll", "pitch", "yaw", "v", "w"} <= set(npz.files)
        assert npz["plan_waypoints"].shape[1] == 3 and len(npz["plan_t"]) == rows[0]["plans"]
        end = np.array([npz["x"][-1], npz["y"][-1]])
        assert np.hypot(*(end - GOAL)) <= 0.5
    assert run.ran == [0, 1]


def test_resume_reruns_only_missing_trials_with_the_same_results(run_dir, tmp_path):
    out, _ = run_dir
    copy = tmp_path / "resume"
    shutil.copytree(out, copy)
    rows = read_trials_csv(copy / "trials.csv")
    RunFolder(copy).trajectory_path(0).unlink()  # trial 0 lost its trajectory
    write_trials_csv(copy / "trials.csv", [rows[0]])  # trial 1 lost its row
    again = run_trials(scenario(), 2, copy, seed=5)
    assert again.ran == [0, 1] and again.skipped == []
    new = read_trials_csv(copy / "trials.csv")
    # The same seed repeats the same trial exactly (everything but wall-clock timings).
    assert [_simulated(r) for r in new] == [_simulated(r) for r in rows]
    kept = run_trials(scenario(), 2, copy, seed=5)
    assert kept.ran == [] and kept.skipped == [0, 1]


def test_resume_refuses_a_folder_of_another_run(run_dir):
    out, _ = run_dir
    from gpnav.errors import ConfigError

    with pytest.raises(ConfigError, match="different run"):
        run_trials(scenario(goal_xy=(4.0, 2.0)), 2, out, seed=5)


def test_noisy_localization_drifts_with_distance_and_is_seeded():
    cfg = TrialConfig(localization="noisy")
    poses = np.zeros((200, 6))
    poses[:, 0] = np.linspace(0.0, 20.0, 200)

    def estimates(seed):
        loc = Localization(cfg, np.random.default_rng(seed))
        out = []
        for p in poses:
            loc.update(p)
            out.append(loc.estimate(p))
        return np.array(out), loc

    a, loc = estimates(1)
    b, _ = estimates(1)
    assert np.array_equal(a, b)
    assert loc.distance_m == pytest.approx(20.0)
    err = np.abs(a[:, :2] - poses[:, :2]).max(axis=1)
    assert err[-20:].mean() > err[:20].mean()  # drift grows with distance
    gt = Localization(TrialConfig(), np.random.default_rng(1))
    assert np.array_equal(gt.estimate(poses[5]), poses[5])


def test_cli_records_a_bag_that_gpnav_map_reads(tmp_path, monkeypatch):
    torch.set_num_threads(1)
    terrain_file = tmp_path / "gentle.npz"
    t = gentle()
    np.savez(terrain_file, heights=t.heights, cell_size=0.1, origin=np.array(t.geometry.origin_xy))
    cfg_file = tmp_path / "small.yaml"
    cfg_file.write_text(
        "lidar: {azimuth_samples: 600}\nsgp: {iterations: 10}\ntrial: {timeout_s: 30}\n"
    )
    monkeypatch.chdir(tmp_path)
    runner = CliRunner()
    result = runner.invoke(
        app,
        [
            "trial",
            "--terrain",
            str(terrain_file),
            "--start",
            "-2,-1",
            "--goal",
            "1,0.5",
            "--n",
            "1",
            "--record",
            "--config",
            str(cfg_file),
            "--out",
            "run",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "success 100%" in result.output
    bag = tmp_path / "run" / "bags" / "trial_000"
    assert bag.is_dir()
    mapped = runner.invoke(
        app, ["map", str(bag), "--out", "maps", "--no-figures", "--config", str(cfg_file)]
    )
    assert mapped.exit_code == 0, mapped.output
    assert sorted((tmp_path / "maps" / "frames").glob("frame_*.npz"))


def test_cli_rejects_bad_input_with_one_line(tmp_path):
    result = CliRunner().invoke(app, ["trial", "--task", "T9", "--out", str(tmp_path / "x")])
    assert result.exit_code == 2
    assert "unknown task" in result.output


def test_scenario_resolves_tasks_presets_and_folders(tmp_path) -> None:
    from pathlib import Path

    import pytest

    from gpnav.errors import InputError
    from gpnav.evaluation.scenario import resolve_scenario

    s = resolve_scenario(task="t3")
    assert (s.env, s.label, s.start_xy, s.goal_xy) == ("B", "T3", (-7.0, -7.0), (10.0, 18.0))
    assert s.cfg.planner.iterations == 1000 and s.cfg.trial.replan_distance_m == 1.4
    assert s.default_dir() == Path("reports/trial-B-T3")
    noisy = resolve_scenario(task="T1", overrides={"trial": {"localization": "noisy"}})
    assert noisy.default_dir("oracle") == Path("reports/trial-A-T1-oracle-noisy")
    custom = resolve_scenario(env="A", start_xy=(1.0, 2.0), goal_xy=(3.0, 4.0))
    assert custom.label == "custom" and custom.cfg.planner.iterations == 1200
    with pytest.raises(InputError, match="belongs to environment A"):
        resolve_scenario(task="T1", env="B")
    with pytest.raises(InputError, match="start"):
        resolve_scenario(env="B")


def test_a_preset_applies_to_a_custom_terrain(tmp_path) -> None:
    from pathlib import Path

    import numpy as np
    import pytest

    from gpnav.errors import InputError
    from gpnav.evaluation.scenario import resolve_scenario

    np.savez(tmp_path / "dem.npz", heights=np.zeros((41, 41)), cell_size=0.5)
    where = {"terrain_path": tmp_path / "dem.npz", "start_xy": (-8.0, 8.0), "goal_xy": (0.0, -4.0)}
    plain = resolve_scenario(**where)
    assert plain.preset is None and plain.cfg.planner.iterations == 1000
    b = resolve_scenario(**where, preset="b")
    assert b.preset == "B" and b.cfg.controller.max_speed_mps == 0.6  # the authors' limit in B
    a = resolve_scenario(**where, preset="A", overrides={"planner": {"iterations": 50}})
    assert a.cfg.robot.slope_crit_rad == 0.5236 and a.cfg.trial.replan_distance_m == 1.8
    assert a.cfg.planner.iterations == 50  # the user's configuration stays on top
    assert a.default_dir() == Path("reports/trial-dem-presetA-custom")
    assert resolve_scenario(task="T3").cfg.controller.max_speed_mps == 0.6
    with pytest.raises(InputError, match="unknown preset"):
        resolve_scenario(**where, preset="C")


def test_a_folder_of_trials_on_another_terrain_is_not_resumed(tmp_path) -> None:
    import json

    import pytest

    from gpnav.errors import ConfigError
    from gpnav.runs.trials import _check_resumable

    header = {"env": "dem", "terrain": "/data/dem.npz", "terrain_apron_m": 0.0, "seed": 0}
    (tmp_path / "summary.json").write_text(json.dumps(header))
    _check_resumable(RunFolder(tmp_path), header)
    with pytest.raises(ConfigError, match="terrain_apron_m differs"):
        _check_resumable(RunFolder(tmp_path), {**header, "terrain_apron_m": 6.0})


def test_looks_between_plans_keep_a_clear_path_and_can_be_turned_off() -> None:
    """On gentle ground the path stays clear: the robot looks again every 2 m and keeps it."""
    from gpnav.evaluation.trial import run_trial

    torch.set_num_threads(1)
    rows = {}
    for rescan in (2.0, 0.0):
        cfg = merge(small_cfg(), {"trial": {"rescan_distance_m": rescan}})
        rows[rescan] = run_trial(gentle(), START, GOAL, cfg, seed=1).row
    assert rows[2.0]["end_reason"] == rows[0.0]["end_reason"] == "goal"
    assert rows[2.0]["looks"] >= 2 and rows[0.0]["looks"] == 0
    # a kept path is no plan: the looks add map steps, not plans
    assert rows[2.0]["plans"] <= rows[0.0]["plans"] + 1
