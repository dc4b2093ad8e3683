"""One closed-loop trial: a Husky in PyBullet drives itself from a start to a goal.

The loop, at the controller's rate (20 Hz):

1. Read the true base pose; the localisation turns it into the robot's estimate.
2. End the trial on one of its end rules (``trial_ends``: goal, localization, off_terrain, tipped,
   timeout, stuck; no_path after too many failed plans).
3. Scan when the schedule says so (``trial_schedule``): plan when there is no path, when it is
   used up, or near the end of a sub-goal path; look, with a method that can, every
   ``rescan_distance_m``. Planning = LiDAR scan at the true sensor pose (attitude and position
   from the estimate) -> the method's map and plan (``gp-rrt``: ``map_scan`` and ``plan_path``,
   the code of ``gpnav map`` and ``gpnav plan``) on the goal converted into the map frame with
   ``world_to_map_xy``; the waypoints come back with ``map_to_world_xy``. A failed plan keeps the
   old path (a look whose path is no longer clear drops it); with none left the robot backs up
   (``trial_recovery``) before it tries again.
   Between these, a method that keeps scans between maps (gp-rrt's point memory) gets a scan
   every ``memory_scan_distance_m`` (a spinning LiDAR scans at 10 Hz, so the blind disc's
   ground is seen from 2-3 m before the robot is on it, not only from where the last map was
   made); it makes no map and no plan.
4. The waypoint follower (or the back-up) turns the estimate into (v, w); the physics advances
   one control period.

Mapping and planning take no simulated time (the simulation waits for them), so the real-time
factor is simulated time over wall time including them. Every random choice (start jitter, range
noise, localisation noise, planner sampling) flows from ``seed`` through independent streams.
The trial records its trajectory, plans and times in a ``TrialRecord`` (``trial_record``).
"""

from __future__ import annotations

import math
import time

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.control.diff_drive import WaypointFollower
from gpnav.errors import InputError
from gpnav.evaluation.methods import MethodContext, MethodStep, make_method
from gpnav.evaluation.trial_ends import EndRules
from gpnav.evaluation.trial_record import TrialRecord, TrialResult
from gpnav.evaluation.trial_recovery import BackUp
from gpnav.evaluation.trial_schedule import ScanSchedule
from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav.ingest.scan import Scan
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.localization import Localization
from gpnav.simulation.terrain import Terrain


def _streams(seed: int) -> dict[str, np.random.Generator | int]:
    jitter, sensor, localization, planner = np.random.SeedSequence(seed).spawn(4)
    return {
        "jitter": np.random.default_rng(jitter),
        "sensor": np.random.default_rng(sensor),
        "localization": np.random.default_rng(localization),
        "planner": int(planner.generate_state(1)[0]),
    }


def _check_point(terrain: Terrain, xy: tuple[float, float], what: str) -> None:
    if not bool(terrain.inside(np.array(xy[0]), np.array(xy[1]))):
        xmin, xmax, ymin, ymax = terrain.bounds_xy
        raise InputError(
            f"{what} ({xy[0]:g}, {xy[1]:g}) lies outside terrain {terrain.name!r} "
            f"(x {xmin:g}..{xmax:g}, y {ymin:g}..{ymax:g})"
        )


def run_trial(
    terrain: Terrain,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    cfg: GpnavConfig,
    seed: int,
    method: str = "gp-rrt",
    keep_scans: bool = False,
) -> TrialResult:
    """Drive from ``start_xy`` to ``goal_xy`` (fixed frame, m) on ``terrain``; see the module doc.

    ``keep_scans`` keeps the trial's scans (with attitude and estimated pose) in the result, for
    ``gpnav.runs.trials.record_scans`` to write as a ROS2 MCAP bag that ``gpnav map`` reads.
    The PyBullet world is this process's shared one (``shared_world``): a worker's next trial on
    the same terrain keeps its heightfield.
    """
    _check_point(terrain, start_xy, "start")
    _check_point(terrain, goal_xy, "goal")
    return _ClosedLoop(terrain, goal_xy, cfg, seed, method, keep_scans).run(start_xy)


class _ClosedLoop:
    """The state of one trial and its steps (see the module doc); ``run`` calls them each control
    period: ``observe``, the end rules, ``sense`` and ``replan`` or ``look`` when the schedule
    says so, ``drive``."""

    def __init__(
        self,
        terrain: Terrain,
        goal_xy: tuple[float, float],
        cfg: GpnavConfig,
        seed: int,
        method: str,
        keep_scans: bool,
    ) -> None:
        self.record = TrialRecord(keep_scans)
        self.terrain, self.cfg, self.tc, self.seed = terrain, cfg, cfg.trial, seed
        self.method = method
        self.rng = _streams(seed)
        self.goal = np.asarray(goal_xy, float)
        self.lidar = Lidar(cfg.lidar)
        # The LiDAR sees the raster the physics drives on (bilinear), not the analytic height
        # function: the same surface, and 10-20x faster to intersect.
        self.surface = Terrain(terrain.heights, terrain.geometry, terrain.name)
        self.localization = Localization(self.tc, self.rng["localization"])
        self.follower = WaypointFollower(cfg.controller)
        self.period_s = 1.0 / cfg.controller.rate_hz
        self.mount = np.array([0.0, 0.0, cfg.robot.sensor_height_m])  # base origin at the ground
        self.ends = EndRules(terrain, self.goal, cfg)
        self.schedule = ScanSchedule(self.tc)
        self.backup = BackUp(self.tc)
        self.failed_in_row = 0
        self.last_scan_xy: np.ndarray | None = None
        self.v_cmd = self.w_cmd = 0.0

    def run(self, start_xy: tuple[float, float]) -> TrialResult:
        """The loop from ``start_xy`` to an end (see the module doc)."""
        self.start(start_xy)
        try:
            while True:
                self.observe()
                reason = self.ends.reason(
                    self.now, self.true_pose, self.rot, self.est, self.record.log
                )
                if reason is not None:
                    break
                if self.schedule.plan_due(self.now, self.est, self.follower, self.backup):
                    reason = self.replan(self.sense())
                elif self.schedule.look_due(
                    self.now, self.est, self.follower, self._can_look, self.backup
                ):
                    reason = self.look(self.sense())
                elif self.memory_due():
                    self.remember()
                if reason is not None:
                    break
                self.drive()
        finally:
            self.world.remove_robot()
        return self.record.result(reason, self.goal, self.cfg.robot, self.start_xy, self.yaw0)

    def start(self, start_xy: tuple[float, float]) -> None:
        """Jitter the start (seeded), build the method and put the robot down, settled."""
        from gpnav.simulation.world import shared_world

        tc, jitter = self.tc, self.rng["jitter"]
        start = np.asarray(start_xy, float) + jitter.uniform(-1, 1, 2) * tc.start_jitter_m
        yaw0 = math.atan2(self.goal[1] - start[1], self.goal[0] - start[0])
        yaw0 += float(jitter.uniform(-1, 1)) * tc.start_jitter_yaw_rad
        self.start_xy, self.yaw0 = (float(start[0]), float(start[1])), yaw0
        self.strategy = make_method(self.method, self.cfg, MethodContext(self.terrain))
        t_phys = time.perf_counter()
        self.world = shared_world(self.terrain, self.start_xy, yaw0, tc)
        self.record.stage["physics"] += time.perf_counter() - t_phys

    def observe(self) -> None:
        """Read the true pose and velocity, update the estimate, log the control period."""
        self.now = self.world.time_s
        self.true_pose = self.world.pose()
        self.rot = self.world.rotation()
        self.localization.update(self.true_pose)
        self.est = self.localization.estimate(self.true_pose)
        v, w = self.world.velocity(self.rot)
        est = self.est
        values = (self.now, *self.true_pose, v, w, self.v_cmd, self.w_cmd, est[0], est[1], est[5])
        self.record.period(values)

    @property
    def _can_look(self) -> bool:
        """The method can keep its path on a new map (``Method``'s optional ``look``)."""
        return hasattr(self.strategy, "look")

    def sense(self) -> Scan:
        """A LiDAR scan at the true sensor pose, with the estimate's attitude and position."""
        self.schedule.scanned(self.now, self.est)
        scan = self._cast(self.record.scan_count)
        self.record.scan(scan)
        return scan

    def _cast(self, index: int) -> Scan:
        """Cast the LiDAR at the true sensor pose; the scan carries the estimate's pose."""
        self.last_scan_xy = self.est[:2].copy()
        t_sense = time.perf_counter()
        sensor_true = self.true_pose[:3] + self.rot @ self.mount
        points, _ = self.lidar.cast(self.surface, sensor_true, self.rot, self.rng["sensor"])
        sensor_est = sensor_true + (self.est[:3] - self.true_pose[:3])
        scan = Scan(
            points=points,
            stamp_ns=int(round(self.now * 1e9)),
            frame_id="velodyne",
            roll=float(self.est[3]),
            pitch=float(self.est[4]),
            yaw=float(self.est[5]),
            position=sensor_est,
            index=index,
            source=f"trial seed {self.seed}",
        )
        self.record.stage["sensing"] += time.perf_counter() - t_sense
        return scan

    def memory_due(self) -> bool:
        """``trial.memory_scan_distance_m`` driven since the last scan, with a method that keeps
        scans between its maps (``remember``)."""
        step = self.tc.memory_scan_distance_m
        return (
            step > 0
            and self.last_scan_xy is not None
            and hasattr(self.strategy, "remember")
            and math.hypot(*(self.est[:2] - self.last_scan_xy)) >= step
        )

    def remember(self) -> None:
        """A scan for the method's memory only: it makes no map and no plan."""
        self.strategy.remember(self._cast(-1))

    def replan(self, scan: Scan) -> str | None:
        """The method's map and plan from ``scan``; a new path for the follower, or on failure
        a back-up; "no_path" after ``max_failed_plans`` failures in a row, else None."""
        goal_map = world_to_map_xy(self.goal, scan.pose)
        step = self.strategy.step(
            scan,
            (float(goal_map[0]), float(goal_map[1])),
            self.rng["planner"] + len(self.record.plan_t),
        )
        return self._follow(step, scan.pose)

    def look(self, scan: Scan) -> str | None:
        """The method's map of ``scan`` with the rest of the path: kept while still clear, else
        the method's new plan (as ``replan``)."""
        follower = self.follower
        rest = np.vstack([self.est[:2], follower.waypoints[follower.index :]])
        goal_map = world_to_map_xy(self.goal, scan.pose)
        step = self.strategy.look(
            scan,
            (float(goal_map[0]), float(goal_map[1])),
            self.rng["planner"] + len(self.record.plan_t),
            world_to_map_xy(rest, scan.pose),
        )
        if step.kept:
            self.record.looks += 1
            self.record.times(step)
            return None
        # the path is no longer clear: without a new plan the robot stops (and backs up, which
        # brings what blocked it out of the blind disc) rather than drive on into it
        follower.set_path(np.zeros((0, 2)))
        return self._follow(step, scan.pose)

    def _follow(self, step: MethodStep, map_pose: np.ndarray) -> str | None:
        """Take a step's plan: a new path for the follower, or on failure a back-up; "no_path"
        after ``max_failed_plans`` failures in a row, else None."""
        self.record.times(step)
        plan = step.plan
        status = plan.status if plan is not None else "map failed"
        if plan is not None and plan.ok and len(plan.waypoints) >= 2:
            wp = plan.waypoints
            world_xy = map_to_world_xy(wp[:, :2], map_pose)
            self.record.plan(self.now, status, np.column_stack([world_xy, wp[:, 2] + map_pose[2]]))
            self.follower.set_path(world_xy)
            self.schedule.plan_to_goal = bool(plan.goal_reached)
            self.failed_in_row = 0
            return None
        self.record.plan(self.now, status, np.zeros((0, 3)))
        self.failed_in_row += 1
        if self.follower.done and self.backup.allowed(self._can_look, self.record.log, self.est):
            self.backup.start(self.now)  # no path: back up, then retry
        return self.ends.after_plan(self.failed_in_row)

    def drive(self) -> None:
        """The follower's (or the back-up's) command, then one control period of physics."""
        if self.backup.active(self.now):
            self.v_cmd, self.w_cmd = self.backup.command()
        else:
            self.v_cmd, self.w_cmd = self.follower.command(self.est[[0, 1, 5]])
        t_phys = time.perf_counter()
        self.world.command(self.v_cmd, self.w_cmd)
        self.world.step_for(self.period_s)
        self.record.stage["physics"] += time.perf_counter() - t_phys
