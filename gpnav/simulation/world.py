"""A Husky on a terrain heightfield in PyBullet (DIRECT mode, one client per world).

The terrain raster becomes a ``GEOM_HEIGHTFIELD``. PyBullet centres a heightfield on the middle of
its x-y extent and on the midpoint of its minimum and maximum height, and reads the flat data with
the x index fastest; so the raster (rows along y, columns along x) is passed row-major with
``numHeightfieldRows`` = W (the x count), and the body is placed at the raster's centre and at
(min + max) / 2. ``tests/simulation/test_world.py`` checks the resulting ground height against
``Terrain.height``.

The Husky (pybullet_data ``husky/husky.urdf``) is driven by VELOCITY_CONTROL on its four wheel
joints from a (v, w) command of a differential drive.

Where the time goes (measured on environment B, benchmarks/RESULTS.md): a physics step costs
about 0.3 ms whatever the solver iterations, the heightfield's size or the chassis' contacts, so
the step rate sets the physics time; 120 Hz drives the same as 240 Hz. Building the 500 x 410
heightfield costs 1-2 s, so ``shared_world`` keeps one world a process and ``reset`` puts a new
robot into it for each trial (the same trajectory as a fresh world, bit for bit: tested).
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from gpnav.config import TrialConfig
from gpnav.errors import GpnavError
from gpnav.simulation.terrain import Terrain

WHEEL_JOINTS = (2, 3, 4, 5)  # front left, front right, rear left, rear right
WHEEL_RADIUS_M = 0.17775
WHEEL_TRACK_M = 2 * 0.2854  # lateral distance between left and right wheels
WHEEL_BASE_M = 2 * 0.256
_LEFT = np.array([1.0, 0.0, 1.0, 0.0])  # which of WHEEL_JOINTS are on the left


@contextmanager
def _quiet_stdio() -> Iterator[None]:
    """Silence the C-level stdout/stderr of PyBullet's URDF importer (it prints warnings)."""
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def wheel_speeds_radps(v_mps: float, w_radps: float) -> np.ndarray:
    """Angular speeds of the four wheels (FL, FR, RL, RR) for a differential-drive command.

    left = (v - w * track / 2) / r, right = (v + w * track / 2) / r.
    """
    left = (v_mps - w_radps * WHEEL_TRACK_M / 2) / WHEEL_RADIUS_M
    right = (v_mps + w_radps * WHEEL_TRACK_M / 2) / WHEEL_RADIUS_M
    return _LEFT * left + (1 - _LEFT) * right


class HuskyWorld:
    """A PyBullet DIRECT client holding one terrain heightfield and one Husky.

    Pose is (x, y, z, roll, pitch, yaw) of the base link in the terrain's fixed frame; roll and
    pitch are what an IMU on the base would report (ROS convention, R = Rz Ry Rx).
    """

    def __init__(
        self,
        terrain: Terrain,
        start_xy: tuple[float, float],
        start_yaw_rad: float,
        cfg: TrialConfig | None = None,
    ) -> None:
        with _quiet_stdio():  # pybullet prints its build time on import
            import pybullet as p
            import pybullet_data

        self._p = p
        self._urdf = os.path.join(pybullet_data.getDataPath(), "husky", "husky.urdf")
        self.cfg = cfg or TrialConfig()
        self.terrain = terrain
        self.robot: int | None = None
        self.client = p.connect(p.DIRECT)
        try:
            p.setGravity(0, 0, -9.81, physicsClientId=self.client)
            # Pyramid friction: with the cone model a skid-steered Husky on a heightfield often
            # cannot turn at all (measured); the pyramid gives consistent skid turning.
            p.setPhysicsEngineParameter(
                deterministicOverlappingPairs=1, enableConeFriction=0, physicsClientId=self.client
            )
            self.ground = self._add_heightfield(terrain)
            self.ground_key = _ground_key(terrain, self.cfg)
            self.reset(start_xy, start_yaw_rad, self.cfg)
        except Exception:
            self.close()
            raise

    def reset(
        self, start_xy: tuple[float, float], start_yaw_rad: float, cfg: TrialConfig | None = None
    ) -> None:
        """A new Husky at ``start_xy`` heading ``start_yaw_rad``, settled for ``settle_s``, the
        clock at 0; the heightfield stays. The old robot is removed first, so the new one meets
        a world with the same bodies and no contacts, as a fresh world would hold."""
        p, cid = self._p, self.client
        self.cfg = cfg or self.cfg
        if _ground_key(self.terrain, self.cfg) != self.ground_key:
            raise GpnavError("HuskyWorld.reset: the ground's friction settings changed")
        self.remove_robot()
        self.dt_s = 1.0 / self.cfg.physics_hz
        p.setTimeStep(self.dt_s, physicsClientId=cid)
        z0 = float(self.terrain.height(np.array(start_xy[0]), np.array(start_xy[1])))
        orn = p.getQuaternionFromEuler([0.0, 0.0, start_yaw_rad])
        # PyBullet replaces the URDF's wheel cylinders by convex hulls unless told otherwise;
        # implicit cylinders are 1.4x faster but stalled 2 of 18 turning manoeuvres (measured).
        flags = p.URDF_USE_IMPLICIT_CYLINDER if self.cfg.implicit_cylinders else 0
        with _quiet_stdio():
            self.robot = p.loadURDF(
                self._urdf,
                [start_xy[0], start_xy[1], z0 + 0.35],
                orn,
                flags=flags,
                physicsClientId=cid,
            )
        p.changeDynamics(
            self.robot, -1, activationState=p.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=cid
        )
        for j in WHEEL_JOINTS:
            p.changeDynamics(
                self.robot,
                j,
                lateralFriction=self.cfg.lateral_friction,
                rollingFriction=self.cfg.rolling_friction,
                spinningFriction=self.cfg.spinning_friction,
                anisotropicFriction=[1.0, self.cfg.wheel_axial_friction_scale, 1.0],
                contactStiffness=self.cfg.wheel_contact_stiffness,
                contactDamping=self.cfg.wheel_contact_damping,
                physicsClientId=cid,
            )
        self.time_s = 0.0
        self.command(0.0, 0.0)
        self.step_for(self.cfg.settle_s)
        self.time_s = 0.0

    def remove_robot(self) -> None:
        """Take the Husky out of the world (the heightfield stays for the next ``reset``)."""
        if self.robot is not None and self.client is not None:
            self._p.removeBody(self.robot, physicsClientId=self.client)
        self.robot = None

    def _add_heightfield(self, terrain: Terrain) -> int:
        p, cid = self._p, self.client
        g = terrain.geometry
        h, w = g.shape
        z = np.asarray(terrain.heights, dtype=np.float64)
        if not np.all(np.isfinite(z)):
            raise GpnavError(f"terrain {terrain.name!r}: heights contain NaN or inf")
        zmin, zmax = float(z.min()), float(z.max())
        shape = p.createCollisionShape(
            p.GEOM_HEIGHTFIELD,
            meshScale=[g.resolution_m, g.resolution_m, 1.0],
            heightfieldTextureScaling=1.0,
            heightfieldData=z.ravel().tolist(),
            numHeightfieldRows=w,
            numHeightfieldColumns=h,
            physicsClientId=cid,
        )
        centre = [
            g.origin_xy[0] + (w - 1) / 2 * g.resolution_m,
            g.origin_xy[1] + (h - 1) / 2 * g.resolution_m,
            (zmin + zmax) / 2,
        ]
        body = p.createMultiBody(0, shape, basePosition=centre, physicsClientId=cid)
        p.changeDynamics(
            body,
            -1,
            lateralFriction=self.cfg.lateral_friction,
            rollingFriction=self.cfg.rolling_friction,
            spinningFriction=self.cfg.spinning_friction,
            physicsClientId=cid,
        )
        return body

    def command(self, v_mps: float, w_radps: float) -> None:
        """Set the wheel velocity targets for linear speed ``v_mps`` and turn rate ``w_radps``."""
        speeds = wheel_speeds_radps(v_mps, w_radps)
        self._p.setJointMotorControlArray(
            self.robot,
            list(WHEEL_JOINTS),
            self._p.VELOCITY_CONTROL,
            targetVelocities=speeds.tolist(),
            forces=[self.cfg.wheel_torque_nm] * 4,
            physicsClientId=self.client,
        )

    def step_for(self, duration_s: float) -> None:
        """Advance the physics by ``duration_s`` (whole steps of ``dt_s``)."""
        steps = max(1, int(round(duration_s / self.dt_s)))
        for _ in range(steps):
            self._p.stepSimulation(physicsClientId=self.client)
        self.time_s += steps * self.dt_s

    def pose(self) -> np.ndarray:
        """True (x, y, z, roll, pitch, yaw) of the base link."""
        pos, orn = self._p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        rpy = self._p.getEulerFromQuaternion(orn)
        return np.array([*pos, *rpy], dtype=np.float64)

    def rotation(self) -> np.ndarray:
        """Base-to-fixed rotation matrix (3 x 3)."""
        _, orn = self._p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        return np.asarray(self._p.getMatrixFromQuaternion(orn), dtype=np.float64).reshape(3, 3)

    def velocity(self, rotation: np.ndarray | None = None) -> tuple[float, float]:
        """Forward speed along the base's heading (m/s) and yaw rate about the fixed z (rad/s);
        ``rotation`` (from ``rotation()``) saves a second query of the orientation."""
        lin, ang = self._p.getBaseVelocity(self.robot, physicsClientId=self.client)
        forward = (self.rotation() if rotation is None else rotation)[:, 0]
        return float(np.dot(lin, forward)), float(ang[2])

    def upright(self) -> bool:
        """False when the base's z axis points below the horizon (upside down)."""
        return bool(self.rotation()[2, 2] > 0.0)

    def ground_height(self, x: float, y: float) -> float:
        """Height of the physics ground at (x, y), by a vertical ray against the heightfield."""
        p = self._p
        top = float(np.max(self.terrain.heights)) + 10.0
        bottom = float(np.min(self.terrain.heights)) - 10.0
        hit = p.rayTest([x, y, top], [x, y, bottom], physicsClientId=self.client)
        for body, _, _, pos, _ in hit:
            if body == self.ground:
                return float(pos[2])
        return float("nan")

    def close(self) -> None:
        """Disconnect the client (idempotent)."""
        if _SHARED.get("world") is self:
            _SHARED.clear()
        if getattr(self, "client", None) is not None:
            try:
                self._p.disconnect(physicsClientId=self.client)
            finally:
                self.client = None

    def __enter__(self) -> HuskyWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _ground_key(terrain: Terrain, cfg: TrialConfig) -> tuple[Any, ...]:
    """What the heightfield body depends on: the raster (by identity) and its friction."""
    return (
        id(terrain.heights),
        terrain.geometry,
        cfg.lateral_friction,
        cfg.rolling_friction,
        cfg.spinning_friction,
    )


_SHARED: dict[str, HuskyWorld] = {}


def shared_world(
    terrain: Terrain,
    start_xy: tuple[float, float],
    start_yaw_rad: float,
    cfg: TrialConfig | None = None,
) -> HuskyWorld:
    """This process's world, reset with a new Husky at the start, when it already holds
    ``terrain`` (the same raster object) with the same ground friction; else a new world, which
    replaces it. A worker that runs many trials on one terrain builds its heightfield once (on
    environment B, 1-2 s a trial otherwise). Do not ``close`` it: ``close_shared_world`` does."""
    cfg = cfg or TrialConfig()
    world = _SHARED.get("world")
    if world is not None and world.client is not None and world.terrain is terrain:
        if world.ground_key == _ground_key(terrain, cfg):
            world.reset(start_xy, start_yaw_rad, cfg)
            return world
    close_shared_world()
    world = HuskyWorld(terrain, start_xy, start_yaw_rad, cfg)
    _SHARED["world"] = world
    return world


def close_shared_world() -> None:
    """Disconnect this process's shared world, if any."""
    world = _SHARED.pop("world", None)
    if world is not None:
        world.close()
