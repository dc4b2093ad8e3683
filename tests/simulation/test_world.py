"""The PyBullet world: the heightfield lies where the terrain says, and the Husky drives."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import TrialConfig
from gpnav.grid import GridGeometry
from gpnav.simulation.terrain import Terrain
from gpnav.simulation.world import HuskyWorld, wheel_speeds_radps


def _tilted_hills() -> Terrain:
    """An asymmetric terrain (not centred on the origin, rectangular, offset heights) so a swap
    of rows and columns or a wrong centre would show."""

    def fn(x, y):
        return 0.5 + 0.3 * np.sin(0.4 * x) + 0.2 * np.cos(0.3 * y) + 0.03 * x - 0.02 * y

    return Terrain.from_function(fn, GridGeometry((181, 241), (-10.0, -5.0), 0.1), "hills")


@pytest.fixture(scope="module")
def world():
    terrain = _tilted_hills()
    w = HuskyWorld(terrain, (3.0, 2.0), 0.5, TrialConfig())
    yield w
    w.close()


def test_heightfield_matches_terrain_heights(world):
    rng = np.random.default_rng(3)
    xy = rng.uniform([-9.0, -4.0], [13.0, 12.0], size=(12, 2))
    xy = xy[np.hypot(xy[:, 0] - 3.0, xy[:, 1] - 2.0) > 1.5]  # away from the robot
    ground = np.array([world.ground_height(x, y) for x, y in xy])
    truth = world.terrain.height(xy[:, 0], xy[:, 1])
    assert np.max(np.abs(ground - truth)) < 0.01


def test_robot_rests_on_the_terrain(world):
    pose = world.pose()
    # The URDF's root (base_footprint) lies on the ground under the base.
    truth = float(world.terrain.height(np.array(pose[0]), np.array(pose[1])))
    assert abs(pose[2] - truth) < 0.05
    assert np.hypot(pose[0] - 3.0, pose[1] - 2.0) < 0.1
    assert abs(pose[5] - 0.5) < 0.05


def test_wheel_speeds_of_a_differential_drive():
    fl, fr, rl, rr = wheel_speeds_radps(0.5, 1.0)
    assert fl == rl and fr == rr
    assert fl == pytest.approx((0.5 - 0.2854) / 0.17775)
    assert fr == pytest.approx((0.5 + 0.2854) / 0.17775)


def test_drives_forward_and_turns():
    flat = Terrain.from_function(lambda x, y: 0.0 * x, GridGeometry.centred(20, 20, 0.1))
    with HuskyWorld(flat, (0.0, 0.0), 0.0, TrialConfig()) as w:
        w.command(0.5, 0.0)
        w.step_for(4.0)
        pose = w.pose()
        v, _ = w.velocity()
        assert v == pytest.approx(0.5, abs=0.05)
        assert 1.6 < pose[0] < 2.1 and abs(pose[1]) < 0.1
        w.command(0.0, 1.0)
        w.step_for(2.0)
        _, turn = w.velocity()
        assert turn > 0.6  # skid-steer turning in place works (with slip)
        assert w.upright()


def test_a_shared_world_keeps_its_heightfield_and_repeats_a_fresh_one():
    from gpnav.simulation.world import close_shared_world, shared_world

    terrain = _tilted_hills()

    def drive(world):
        world.command(0.5, 0.4)
        world.step_for(2.0)
        return world.pose()

    first = shared_world(terrain, (3.0, 2.0), 0.5, TrialConfig())
    client, ground = first.client, first.ground
    a = drive(first)
    other = drive(shared_world(terrain, (0.0, 6.0), -1.0, TrialConfig()))  # the next trial
    again = shared_world(terrain, (3.0, 2.0), 0.5, TrialConfig())
    assert (again.client, again.ground) == (client, ground)  # no new heightfield
    assert np.array_equal(drive(again), a) and not np.array_equal(other, a)
    close_shared_world()
    with HuskyWorld(terrain, (3.0, 2.0), 0.5, TrialConfig()) as fresh:
        assert np.array_equal(drive(fresh), a)
