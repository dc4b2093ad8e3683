"""The closed loop's rules one by one: the end rules, the scan schedule and the back-up."""

from __future__ import annotations

import numpy as np

from gpnav.config import GpnavConfig, TrialConfig
from gpnav.control.diff_drive import WaypointFollower
from gpnav.evaluation.trial_ends import EndRules, stuck, tipped
from gpnav.evaluation.trial_recovery import BackUp, retraces
from gpnav.evaluation.trial_schedule import ScanSchedule
from gpnav.grid import GridGeometry
from gpnav.simulation.terrain import Terrain

GOAL = np.array([4.0, 0.0])
UPRIGHT = np.eye(3)


def _rules() -> EndRules:
    flat = Terrain.from_function(
        lambda x, y: 0.0 * x, GridGeometry.centred(20.0, 20.0, 0.5), "flat"
    )
    return EndRules(flat, GOAL, GpnavConfig())


def _pose(x: float, y: float, roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    return np.array([x, y, 0.0, roll, pitch, 0.0])


def test_end_rules_in_their_order() -> None:
    rules, log = _rules(), {"t": [0.0, 5.0, 20.0], "x": [0.0, 0.0, 0.1], "y": [0.0, 0.0, 0.0]}
    assert rules.reason(1.0, _pose(0.0, 0.0), UPRIGHT, _pose(0.0, 0.0), log) is None
    assert rules.reason(1.0, _pose(3.8, 0.0), UPRIGHT, _pose(3.8, 0.0), log) == "goal"
    # the estimate at the goal while the robot truly is not
    assert rules.reason(1.0, _pose(2.0, 0.0), UPRIGHT, _pose(4.0, 0.0), log) == "localization"
    assert rules.reason(1.0, _pose(9.9, 0.0), UPRIGHT, _pose(9.9, 0.0), log) == "off_terrain"
    assert rules.reason(1.0, _pose(0.0, 0.0, 1.3), UPRIGHT, _pose(0.0, 0.0), log) == "tipped"
    assert rules.reason(200.0, _pose(0.0, 0.0), UPRIGHT, _pose(0.0, 0.0), log) == "timeout"
    assert rules.reason(20.0, _pose(0.1, 0.0), UPRIGHT, _pose(0.1, 0.0), log) == "stuck"
    assert rules.after_plan(7) is None and rules.after_plan(8) == "no_path"


def test_tipped_and_stuck() -> None:
    assert tipped(_pose(0.0, 0.0), -UPRIGHT, 1.2)  # upside down
    assert not tipped(_pose(0.0, 0.0, 1.1, -1.1), UPRIGHT, 1.2)
    log = {"t": [0.0, 5.0, 10.0], "x": [0.0, 1.0, 2.0], "y": [0.0, 0.0, 0.0]}
    assert not stuck(4.0, _pose(0.0, 0.0), log, 5.0, 0.25)  # within the first window
    assert stuck(10.0, _pose(1.1, 0.0), log, 5.0, 0.25)  # 0.1 m from where it was 5 s ago
    assert not stuck(10.0, _pose(2.0, 0.0), log, 5.0, 0.25)


def test_schedule_plans_without_a_path_and_looks_along_one() -> None:
    tc, follower = TrialConfig(), WaypointFollower()
    schedule, backup = ScanSchedule(tc), BackUp(tc)
    here = _pose(0.0, 0.0)
    assert schedule.plan_due(0.0, here, follower, backup)  # no path
    schedule.scanned(0.0, here)
    follower.set_path(np.array([[0.0, 0.0], [10.0, 0.0]]))
    assert not schedule.plan_due(0.5, here, follower, backup)
    far = _pose(tc.rescan_distance_m, 0.0)
    assert not schedule.look_due(0.5, far, follower, True, backup)  # too soon
    assert schedule.look_due(2.0, far, follower, True, backup)
    assert not schedule.look_due(2.0, far, follower, False, backup)  # a method that cannot look
    backup.start(2.0)
    assert backup.active(3.0) and not schedule.may_scan(3.0, backup)
    assert backup.over(2.0 + tc.recovery_reverse_s)
    assert backup.command() == (-tc.recovery_speed_mps, 0.0)


def test_a_back_up_retraces_the_robot_s_own_track() -> None:
    track = np.column_stack([np.linspace(-3.0, 0.0, 31), np.zeros(31)])  # drove +x to (0, 0)
    assert retraces(track, np.array([0.0, 0.0, 0.0]), 0.6, 0.3)  # straight back along it
    assert not retraces(track, np.array([0.0, 0.0, np.pi / 2]), 0.6, 0.3)  # turned: blind
    assert not retraces(track[:3], np.array([-2.8, 0.0, 0.0]), 0.6, 0.3)  # beyond its start
    assert retraces(track[:0], np.array([0.0, 0.0, 0.0]), 0.0, 0.3)  # no back-up at all
    assert not retraces(track[:0], np.array([0.0, 0.0, 0.0]), 0.6, 0.3)
    # a looking method backs up only along its own estimated track; the baselines always may
    log = {"est_x": track[:, 0].tolist(), "est_y": track[:, 1].tolist()}
    backup = BackUp(TrialConfig())
    assert backup.allowed(True, log, _pose(0.0, 0.0)) and backup.allowed(False, {}, _pose(5, 5))
    assert not backup.allowed(True, log, np.array([0.0, 0.0, 0.0, 0.0, 0.0, np.pi / 2]))
