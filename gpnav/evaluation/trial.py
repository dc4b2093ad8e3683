"""One closed-loop trial: a Husky in PyBullet drives itself from a start to a goal.

The loop, at the controller's rate (20 Hz):

1. Read the true base pose; the localisation turns it into the robot's estimate.
2. End the trial on: the goal within ``goal_tolerance_m`` (true position; "goal"), the robot's own
   estimate at the goal (within the controller's waypoint tolerance, where it would stop) while
   it truly is not ("localization"), |roll| or |pitch| beyond
   ``tip_angle_rad`` or upside down ("tipped"), the base within half a robot width of the
   terrain's border ("off_terrain"), less than ``stuck_distance_m`` moved in
   ``stuck_window_s`` ("stuck"), ``max_failed_plans`` plans in a row without a path ("no_path"),
   or ``timeout_s`` ("timeout").
3. Plan when there is no path, when it is used up, or when the robot is within
   ``replan_distance_m`` of its end and the end is a sub-goal (not the goal); at most once per
   ``min_replan_interval_s``. Planning = LiDAR scan at the true sensor pose (attitude and
   position from the estimate) -> the method's map and plan (``gp-rrt``: ``map_scan`` and
   ``plan_path``, the code of ``gpnav map`` and ``gpnav plan``) on the goal converted into the map
   frame with ``world_to_map_xy``; the waypoints come back with ``map_to_world_xy``. A failed
   plan keeps the old path (a look whose path is no longer clear drops it); with none left the
   robot backs up for ``recovery_reverse_s`` (at ``recovery_speed_mps``) before it tries again,
   since a robot whose own cell the map deems untraversable never gets a path where it stands,
   and an edge it stands at is in its blind disc. A method that looks (gp-rrt) backs up only
   over ground it has driven (every point of the stretch behind it within
   ``_RETRACE_TOLERANCE_M`` of its own estimated track): reversing is blind. The baselines back
   up as before (with the restriction, grid-rrt ended no_path in 9 of 30 T4 trials).
4. The waypoint follower turns the estimate into (v, w); the physics advances one control period.

Mapping and planning take no simulated time (the simulation waits for them), so the real-time
factor is simulated time over wall time including them. Every random choice (start jitter, range
noise, localisation noise, planner sampling) flows from ``seed`` through independent streams.
"""

from __future__ import annotations

import bisect
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gpnav.config import GpnavConfig
from gpnav.control.diff_drive import WaypointFollower
from gpnav.errors import GpnavError, InputError
from gpnav.evaluation.methods import MethodContext, MethodStep, make_method
from gpnav.evaluation.metrics import trajectory_metrics
from gpnav.grid import map_to_world_xy, world_to_map_xy
from gpnav.ingest.scan import Scan
from gpnav.simulation.lidar import Lidar
from gpnav.simulation.localization import Localization
from gpnav.simulation.terrain import Terrain

# Row columns measured in wall-clock time: the only ones that differ when a seed is rerun.
WALL_CLOCK_KEYS = (
    "map_time_total_s",
    "map_time_median_s",
    "plan_time_total_s",
    "plan_time_median_s",
    "physics_time_s",
    "sensing_time_s",
    "wall_time_s",
    "real_time_factor",
)
_RETRACE_TOLERANCE_M = 0.3  # a back-up keeps this close to the robot's own track
END_REASONS = ("goal", "localization", "off_terrain", "tipped", "stuck", "no_path", "timeout")
TRAJECTORY_KEYS = (
    "t",
    "x",
    "y",
    "z",
    "roll",
    "pitch",
    "yaw",
    "v",
    "w",
    "v_cmd",
    "w_cmd",
    "est_x",
    "est_y",
    "est_yaw",
)


@dataclass
class TrialResult:
    """Metrics of one trial (``row``: one line of trials.csv), its trajectory and its plans.

    ``trajectory`` holds arrays named ``TRAJECTORY_KEYS`` at the control rate (fixed frame; v, w
    measured, v_cmd, w_cmd commanded). ``plans`` holds, per plan: ``plan_t`` (s),
    ``plan_status``, ``plan_offsets`` (start of each plan's rows in ``plan_waypoints``) and
    ``plan_waypoints`` (M x 3, fixed frame).
    """

    row: dict[str, Any]
    trajectory: dict[str, np.ndarray]
    plans: dict[str, np.ndarray]
    scans: list[Scan] = field(default_factory=list)

    @property
    def success(self) -> bool:
        return bool(self.row["success"])

    @property
    def end_reason(self) -> str:
        return str(self.row["end_reason"])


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
    ``record_scans`` to write as a ROS2 MCAP bag that ``gpnav map`` reads. The PyBullet world is
    this process's shared one (``shared_world``): a worker's next trial on the same terrain keeps
    its heightfield.
    """
    _check_point(terrain, start_xy, "start")
    _check_point(terrain, goal_xy, "goal")
    loop = _ClosedLoop(terrain, goal_xy, cfg, seed, method, record=keep_scans)
    loop.start(start_xy)
    try:
        while True:
            loop.observe()
            reason = loop.end_reason()
            if reason is not None:
                break
            if loop.plan_due():
                reason = loop.replan(loop.sense())
            elif loop.look_due():
                reason = loop.look(loop.sense())
            if reason is not None:
                break
            loop.drive()
    finally:
        loop.world.remove_robot()
    return loop.result(reason)


class _ClosedLoop:
    """The state of one trial and its steps (see the module doc), in the order ``run_trial``
    calls them each control period: ``observe``, ``end_reason``, ``plan_due``, ``sense``,
    ``replan`` (or ``look_due``, ``sense``, ``look``), ``drive``; ``result`` at the end."""

    def __init__(
        self,
        terrain: Terrain,
        goal_xy: tuple[float, float],
        cfg: GpnavConfig,
        seed: int,
        method: str,
        record: bool,
    ) -> None:
        self.wall0 = time.perf_counter()
        self.terrain, self.cfg, self.tc, self.seed = terrain, cfg, cfg.trial, seed
        self.method, self.record = method, record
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
        self.log: dict[str, list[float]] = {k: [] for k in TRAJECTORY_KEYS}
        self.plan_t: list[float] = []
        self.plan_status: list[str] = []
        self.plan_waypoints: list[np.ndarray] = []
        self.map_times: list[float] = []
        self.plan_times: list[float] = []
        self.scans: list[Scan] = []
        self.stage = {"physics": 0.0, "sensing": 0.0}
        self.failed_in_row = 0
        self.looks = 0  # scans between plans that kept the path
        self.scan_xy: np.ndarray | None = None  # estimated position of the last scan
        self.plan_to_goal = False
        self.last_attempt = -math.inf
        self.reverse_until = -math.inf
        self.v_cmd = self.w_cmd = 0.0
        # Wheels leave the heightfield once the base comes within half a width of its border.
        half = cfg.robot.width_m / 2
        xmin, xmax, ymin, ymax = terrain.bounds_xy
        self.inner = (xmin + half, xmax - half, ymin + half, ymax - half)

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
        self.stage["physics"] += time.perf_counter() - t_phys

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
        for key, value in zip(TRAJECTORY_KEYS, values, strict=True):
            self.log[key].append(float(value))

    def end_reason(self) -> str | None:
        """Why the trial ends now (one of ``END_REASONS``), or None while it goes on."""
        tc, pose, now = self.tc, self.true_pose, self.now
        if math.hypot(*(pose[:2] - self.goal)) <= tc.goal_tolerance_m:
            return "goal"
        # The robot stops where it believes the goal is (its controller's waypoint tolerance);
        # had it truly come within the goal tolerance, that was a success above.
        if math.hypot(*(self.est[:2] - self.goal)) <= self.cfg.controller.waypoint_tolerance_m:
            return "localization"
        x0, x1, y0, y1 = self.inner
        if not (x0 <= pose[0] <= x1 and y0 <= pose[1] <= y1):
            return "off_terrain"
        if max(abs(pose[3]), abs(pose[4])) > tc.tip_angle_rad or not self.rot[2, 2] > 0.0:
            return "tipped"
        if now >= tc.timeout_s:
            return "timeout"
        if now >= tc.stuck_window_s:
            back = bisect.bisect_left(self.log["t"], now - tc.stuck_window_s)
            past = np.array([self.log["x"][back], self.log["y"][back]])
            if math.hypot(*(pose[:2] - past)) < tc.stuck_distance_m:
                return "stuck"
        return None

    def plan_due(self) -> bool:
        """No path, its end reached, or near the end of a sub-goal path; not too soon after the
        last attempt, nor while backing up."""
        tc = self.tc
        end = self.follower.end_xy
        near_end = (
            end is not None
            and not self.plan_to_goal
            and math.hypot(*(self.est[:2] - end)) <= tc.replan_distance_m
        )
        return (self.follower.done or near_end) and self._may_scan()

    def look_due(self) -> bool:
        """Following a path, ``rescan_distance_m`` driven since the last scan, with a method
        that can look (keep its path on a new map); not too soon after the last scan."""
        tc = self.tc
        return (
            tc.rescan_distance_m > 0
            and self._can_look
            and not self.follower.done
            and self.scan_xy is not None
            and math.hypot(*(self.est[:2] - self.scan_xy)) >= tc.rescan_distance_m
            and self._may_scan()
        )

    @property
    def _can_look(self) -> bool:
        """The method can keep its path on a new map (``Method``'s optional ``look``)."""
        return hasattr(self.strategy, "look")

    def _may_scan(self) -> bool:
        """Not too soon after the last scan (``min_replan_interval_s``), nor while backing up."""
        now = self.now
        return (
            now - self.last_attempt >= self.tc.min_replan_interval_s and now >= self.reverse_until
        )

    def sense(self) -> Scan:
        """A LiDAR scan at the true sensor pose, with the estimate's attitude and position."""
        self.last_attempt = self.now
        self.scan_xy = self.est[:2].copy()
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
            index=len(self.plan_t) + self.looks,
            source=f"trial seed {self.seed}",
        )
        self.stage["sensing"] += time.perf_counter() - t_sense
        if self.record:
            self.scans.append(scan)
        return scan

    def replan(self, scan: Scan) -> str | None:
        """The method's map and plan from ``scan``; a new path for the follower, or on failure
        a back-up; "no_path" after ``max_failed_plans`` failures in a row, else None."""
        goal_map = world_to_map_xy(self.goal, scan.pose)
        step = self.strategy.step(
            scan, (float(goal_map[0]), float(goal_map[1])), self.rng["planner"] + len(self.plan_t)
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
            self.rng["planner"] + len(self.plan_t),
            world_to_map_xy(rest, scan.pose),
        )
        if step.kept:
            self.looks += 1
            self._note_times(step)
            return None
        # the path is no longer clear: without a new plan the robot stops (and backs up, which
        # brings what blocked it out of the blind disc) rather than drive on into it
        follower.set_path(np.zeros((0, 2)))
        return self._follow(step, scan.pose)

    def _note_times(self, step: MethodStep) -> None:
        self.map_times.append(step.map_time_s)
        self.plan_times.append(step.plan_time_s)

    def _follow(self, step: MethodStep, map_pose: np.ndarray) -> str | None:
        """Take a step's plan: a new path for the follower, or on failure a back-up; "no_path"
        after ``max_failed_plans`` failures in a row, else None."""
        tc = self.tc
        self._note_times(step)
        self.plan_t.append(self.now)
        plan = step.plan
        self.plan_status.append(plan.status if plan is not None else "map failed")
        if plan is not None and plan.ok and len(plan.waypoints) >= 2:
            wp = plan.waypoints
            world_xy = map_to_world_xy(wp[:, :2], map_pose)
            self.plan_waypoints.append(np.column_stack([world_xy, wp[:, 2] + map_pose[2]]))
            self.follower.set_path(world_xy)
            self.plan_to_goal = bool(plan.goal_reached)
            self.failed_in_row = 0
            return None
        self.plan_waypoints.append(np.zeros((0, 3)))
        self.failed_in_row += 1
        if self.follower.done and self._may_back_up():  # no path: back up, then retry
            self.reverse_until = self.now + tc.recovery_reverse_s
        return "no_path" if self.failed_in_row >= tc.max_failed_plans else None

    def _may_back_up(self) -> bool:
        """A method that looks (it maps the drops and unseen ground it must not drive into)
        backs up only over ground it has driven; the baselines back up as they always did."""
        if not self._can_look:
            return True
        tc, est = self.tc, self.est
        track = np.column_stack([self.log["est_x"], self.log["est_y"]])
        length = tc.recovery_speed_mps * tc.recovery_reverse_s
        return retraces(track, est[[0, 1, 5]], length, _RETRACE_TOLERANCE_M)

    def drive(self) -> None:
        """The follower's (or the back-up's) command, then one control period of physics."""
        if self.now < self.reverse_until:
            self.v_cmd, self.w_cmd = -self.tc.recovery_speed_mps, 0.0
        else:
            self.v_cmd, self.w_cmd = self.follower.command(self.est[[0, 1, 5]])
        t_phys = time.perf_counter()
        self.world.command(self.v_cmd, self.w_cmd)
        self.world.step_for(self.period_s)
        self.stage["physics"] += time.perf_counter() - t_phys

    def result(self, end_reason: str) -> TrialResult:
        """The trial's metrics row, trajectory arrays and plans."""
        trajectory = {k: np.asarray(v, dtype=np.float64) for k, v in self.log.items()}
        wall_s = time.perf_counter() - self.wall0
        metrics = trajectory_metrics(
            trajectory["t"],
            np.column_stack([trajectory["x"], trajectory["y"], trajectory["z"]]),
            trajectory["roll"],
            trajectory["pitch"],
            self.cfg.robot,
        )
        final = np.array([trajectory["x"][-1], trajectory["y"][-1]])
        map_times, plan_times = self.map_times, self.plan_times
        row: dict[str, Any] = {
            "success": end_reason == "goal",
            "end_reason": end_reason,
            **metrics,
            "replans": max(len(self.plan_t) - 1, 0),
            "plans": len(self.plan_t),
            "looks": self.looks,
            "failed_plans": sum(s not in ("goal", "subgoal") for s in self.plan_status),
            "final_goal_distance_m": float(np.hypot(*(final - self.goal))),
            "map_time_total_s": float(np.sum(map_times)),
            "map_time_median_s": float(np.median(map_times)) if map_times else math.nan,
            "plan_time_total_s": float(np.sum(plan_times)),
            "plan_time_median_s": float(np.median(plan_times)) if plan_times else math.nan,
            "physics_time_s": self.stage["physics"],
            "sensing_time_s": self.stage["sensing"],
            "wall_time_s": wall_s,
            "real_time_factor": metrics["time_s"] / wall_s if wall_s > 0 else math.nan,
            "start_x": self.start_xy[0],
            "start_y": self.start_xy[1],
            "start_yaw": self.yaw0,
        }
        waypoints = self.plan_waypoints
        offsets = np.cumsum([0] + [len(w) for w in waypoints])[:-1]
        plans = {
            "plan_t": np.asarray(self.plan_t, dtype=np.float64),
            "plan_status": np.asarray(self.plan_status, dtype=str),
            "plan_offsets": np.asarray(offsets, dtype=np.int64),
            "plan_waypoints": np.concatenate(waypoints) if waypoints else np.zeros((0, 3)),
        }
        return TrialResult(row=row, trajectory=trajectory, plans=plans, scans=self.scans)


def retraces(
    track_xy: np.ndarray, pose_xy_yaw: np.ndarray, length_m: float, tolerance_m: float
) -> bool:
    """Whether backing up ``length_m`` straight from ``pose_xy_yaw`` (x, y in m, yaw in rad)
    keeps every 0.1 m of the way within ``tolerance_m`` of a point of ``track_xy`` (n, 2): the
    robot then reverses over ground it has driven (a no-length back-up always does)."""
    track = np.asarray(track_xy, dtype=np.float64).reshape(-1, 2)
    steps = int(np.ceil(max(length_m, 0.0) / 0.1))
    if steps == 0:
        return True
    if len(track) == 0:
        return False
    x, y, yaw = (float(v) for v in pose_xy_yaw)
    s = np.linspace(0.0, length_m, steps + 1)[1:, None]
    behind = np.array([x, y]) - s * np.array([math.cos(yaw), math.sin(yaw)])
    gaps = np.hypot(*(behind[:, None, :] - track[None, :, :]).transpose(2, 0, 1)).min(axis=1)
    return bool(np.all(gaps <= tolerance_m))


def record_scans(path: str | Path, scans: list[Scan]) -> None:
    """A trial's scans as a ROS2 MCAP bag at ``path`` (nothing for no scans)."""
    from gpnav.ingest.writers import write_bag

    if not scans:
        return
    try:
        write_bag(path, scans, kind="mcap")
    except (OSError, ValueError) as exc:
        raise GpnavError(f"{path}: cannot write the trial's bag ({exc})") from exc
