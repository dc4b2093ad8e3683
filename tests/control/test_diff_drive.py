"""The polar go-to-goal law and the waypoint follower (pure numpy, unicycle kinematics)."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import ControllerConfig
from gpnav.control.diff_drive import WaypointFollower, polar_command, wrap_angle


def test_polar_law_values_and_saturation():
    cfg = ControllerConfig()
    # Target 0.2 m straight ahead, heading along the line of sight: v = k_rho rho, w = 0.
    v, w = polar_command(np.array([0.0, 0.0, 0.0]), np.array([0.2, 0.0]), 0.0, cfg)
    assert v == pytest.approx(1.6 * 0.2)
    assert w == pytest.approx(0.0)
    # Far ahead: v saturates at max speed.
    v, _ = polar_command(np.array([0.0, 0.0, 0.0]), np.array([5.0, 0.0]), 0.0, cfg)
    assert v == pytest.approx(cfg.max_speed_mps)
    # Small bearing alpha = 0.1, beta = heading - bearing = -0.1: w = 8.4 * 0.1 + (-1.2)(-0.1).
    target = np.array([np.cos(0.1), np.sin(0.1)]) * 0.3
    _, w = polar_command(np.array([0.0, 0.0, 0.0]), target, 0.0, cfg)
    assert w == pytest.approx(8.4 * 0.1 + 1.2 * 0.1, rel=1e-6)
    # Behind: turn at the limit, no forward speed.
    v, w = polar_command(np.array([0.0, 0.0, 0.0]), np.array([-2.0, 0.1]), 0.0, cfg)
    assert v == 0.0 and abs(w) == pytest.approx(cfg.max_turn_radps)


def test_wrap_angle():
    assert wrap_angle(3 * np.pi / 2) == pytest.approx(-np.pi / 2)
    assert wrap_angle(-0.5) == pytest.approx(-0.5)


def test_follower_reaches_every_waypoint_of_an_l_shaped_path():
    cfg = ControllerConfig()
    follower = WaypointFollower(cfg)
    path = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    follower.set_path(path)
    pose = np.array([0.0, 0.0, 0.0])
    dt = 1.0 / cfg.rate_hz
    closest = np.full(len(path), np.inf)
    for _ in range(400):
        v, w = follower.command(pose)
        if follower.done:
            break
        pose = pose + dt * np.array([v * np.cos(pose[2]), v * np.sin(pose[2]), w])
        closest = np.minimum(closest, np.hypot(*(path - pose[:2]).T))
    assert follower.done
    assert np.all(closest[1:] <= cfg.waypoint_tolerance_m + 0.05)
    assert np.hypot(*(pose[:2] - path[-1])) <= cfg.waypoint_tolerance_m
    assert follower.command(pose) == (0.0, 0.0)
