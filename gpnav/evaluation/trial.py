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
   plan keeps the old path; with none left the robot backs up for ``recovery_reverse_s`` (at
   ``recovery_speed_mps``) before it tries again, since a robot whose own cell the map deems
   untraversable never gets a path where it stands.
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
from gpnav.evaluation.methods import MethodContext, make_method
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
    record_path: str | Path | None = None,
    method: str = "gp-rrt",
) -> TrialResult:
    """Drive from ``start_xy`` to ``goal_xy`` (fixed frame, m) on ``terrain``; see the module doc.

    With ``record_path`` the trial's scans (with attitude and estimated pose) are written there as
    a ROS2 MCAP bag that ``gpnav map`` reads.
    """
    from gpnav.simulation.world import HuskyWorld

    _check_point(terrain, start_xy, "start")
    _check_point(terrain, goal_xy, "goal")
    tc = cfg.trial
    wall0 = time.perf_counter()
    rng = _streams(seed)
    start = np.asarray(start_xy, float) + rng["jitter"].uniform(-1, 1, 2) * tc.start_jitter_m
    goal = np.asarray(goal_xy, float)
    yaw0 = math.atan2(goal[1] - start[1], goal[0] - start[0])
    yaw0 += float(rng["jitter"].uniform(-1, 1)) * tc.start_jitter_yaw_rad
    strategy = make_method(method, cfg, MethodContext(terrain))
    lidar = Lidar(cfg.lidar)
    # The LiDAR sees the raster the physics drives on (bilinear), not the analytic height
    # function: the same surface, and 10-20x faster to intersect.
    surface = Terrain(terrain.heights, terrain.geometry, terrain.name)
    localization = Localization(tc, rng["localization"])
    follower = WaypointFollower(cfg.controller)
    period_s = 1.0 / cfg.controller.rate_hz
    mount = np.array([0.0, 0.0, cfg.lidar.mount_height_m])

    log: dict[str, list[float]] = {k: [] for k in TRAJECTORY_KEYS}
    plan_t: list[float] = []
    plan_status: list[str] = []
    plan_waypoints: list[np.ndarray] = []
    map_times: list[float] = []
    plan_times: list[float] = []
    scans: list[Scan] = []
    stage = {"physics": 0.0, "sensing": 0.0}
    failed_in_row = 0
    plan_to_goal = False
    last_attempt = -math.inf
    reverse_until = -math.inf
    end_reason = "timeout"
    v_cmd = w_cmd = 0.0

    t_phys = time.perf_counter()
    world = HuskyWorld(terrain, (float(start[0]), float(start[1])), yaw0, tc)
    stage["physics"] += time.perf_counter() - t_phys
    # Wheels leave the heightfield once the base comes within half a width of its border.
    half = cfg.robot.width_m / 2
    xmin, xmax, ymin, ymax = terrain.bounds_xy
    inner = (xmin + half, xmax - half, ymin + half, ymax - half)
    try:
        while True:
            now = world.time_s
            true_pose = world.pose()
            localization.update(true_pose)
            est = localization.estimate(true_pose)
            v, w = world.velocity()
            for key, value in zip(
                TRAJECTORY_KEYS,
                (now, *true_pose, v, w, v_cmd, w_cmd, est[0], est[1], est[5]),
                strict=True,
            ):
                log[key].append(float(value))

            if math.hypot(*(true_pose[:2] - goal)) <= tc.goal_tolerance_m:
                end_reason = "goal"
                break
            # The robot stops where it believes the goal is (its controller's waypoint
            # tolerance); had it truly come within the goal tolerance, that was a success above.
            if math.hypot(*(est[:2] - goal)) <= cfg.controller.waypoint_tolerance_m:
                end_reason = "localization"
                break
            if not (inner[0] <= true_pose[0] <= inner[1] and inner[2] <= true_pose[1] <= inner[3]):
                end_reason = "off_terrain"
                break
            if max(abs(true_pose[3]), abs(true_pose[4])) > tc.tip_angle_rad or not world.upright():
                end_reason = "tipped"
                break
            if now >= tc.timeout_s:
                end_reason = "timeout"
                break
            if now >= tc.stuck_window_s:
                back = bisect.bisect_left(log["t"], now - tc.stuck_window_s)
                past = np.array([log["x"][back], log["y"][back]])
                if math.hypot(*(true_pose[:2] - past)) < tc.stuck_distance_m:
                    end_reason = "stuck"
                    break

            end = follower.end_xy
            near_end = (
                end is not None
                and not plan_to_goal
                and math.hypot(*(est[:2] - end)) <= tc.replan_distance_m
            )
            due = now - last_attempt >= tc.min_replan_interval_s and now >= reverse_until
            if (follower.done or near_end) and due:
                last_attempt = now
                t_sense = time.perf_counter()
                rot = world.rotation()
                sensor_true = true_pose[:3] + rot @ mount
                points, _ = lidar.cast(surface, sensor_true, rot, rng["sensor"])
                sensor_est = sensor_true + (est[:3] - true_pose[:3])
                scan = Scan(
                    points=points,
                    stamp_ns=int(round(now * 1e9)),
                    frame_id="velodyne",
                    roll=float(est[3]),
                    pitch=float(est[4]),
                    yaw=float(est[5]),
                    position=sensor_est,
                    index=len(plan_t),
                    source=f"trial seed {seed}",
                )
                stage["sensing"] += time.perf_counter() - t_sense
                if record_path is not None:
                    scans.append(scan)
                map_pose = scan.pose
                goal_map = world_to_map_xy(goal, map_pose)
                step = strategy.step(
                    scan, (float(goal_map[0]), float(goal_map[1])), rng["planner"] + len(plan_t)
                )
                map_times.append(step.map_time_s)
                plan_times.append(step.plan_time_s)
                plan_t.append(now)
                ok = step.plan is not None and step.plan.ok and len(step.plan.waypoints) >= 2
                plan_status.append(step.plan.status if step.plan is not None else "map failed")
                if ok:
                    wp = step.plan.waypoints
                    world_xy = map_to_world_xy(wp[:, :2], map_pose)
                    world_wp = np.column_stack([world_xy, wp[:, 2] + map_pose[2]])
                    plan_waypoints.append(world_wp)
                    follower.set_path(world_xy)
                    plan_to_goal = bool(step.plan.goal_reached)
                    failed_in_row = 0
                else:
                    plan_waypoints.append(np.zeros((0, 3)))
                    failed_in_row += 1
                    if follower.done:  # standing where no path starts: back up, then retry
                        reverse_until = now + tc.recovery_reverse_s
                    if failed_in_row >= tc.max_failed_plans:
                        end_reason = "no_path"
                        break

            if now < reverse_until:
                v_cmd, w_cmd = -tc.recovery_speed_mps, 0.0
            else:
                v_cmd, w_cmd = follower.command(est[[0, 1, 5]])
            t_phys = time.perf_counter()
            world.command(v_cmd, w_cmd)
            world.step_for(period_s)
            stage["physics"] += time.perf_counter() - t_phys
    finally:
        world.close()

    trajectory = {k: np.asarray(v, dtype=np.float64) for k, v in log.items()}
    wall_s = time.perf_counter() - wall0
    metrics = trajectory_metrics(
        trajectory["t"],
        np.column_stack([trajectory["x"], trajectory["y"], trajectory["z"]]),
        trajectory["roll"],
        trajectory["pitch"],
        cfg.robot,
    )
    final = np.array([trajectory["x"][-1], trajectory["y"][-1]])
    row: dict[str, Any] = {
        "success": end_reason == "goal",
        "end_reason": end_reason,
        **metrics,
        "replans": max(len(plan_t) - 1, 0),
        "plans": len(plan_t),
        "failed_plans": sum(s not in ("goal", "subgoal") for s in plan_status),
        "final_goal_distance_m": float(np.hypot(*(final - goal))),
        "map_time_total_s": float(np.sum(map_times)),
        "map_time_median_s": float(np.median(map_times)) if map_times else math.nan,
        "plan_time_total_s": float(np.sum(plan_times)),
        "plan_time_median_s": float(np.median(plan_times)) if plan_times else math.nan,
        "physics_time_s": stage["physics"],
        "sensing_time_s": stage["sensing"],
        "wall_time_s": wall_s,
        "real_time_factor": metrics["time_s"] / wall_s if wall_s > 0 else math.nan,
        "start_x": float(start[0]),
        "start_y": float(start[1]),
        "start_yaw": yaw0,
    }
    offsets = np.cumsum([0] + [len(w) for w in plan_waypoints])[:-1]
    plans = {
        "plan_t": np.asarray(plan_t, dtype=np.float64),
        "plan_status": np.asarray(plan_status, dtype=str),
        "plan_offsets": np.asarray(offsets, dtype=np.int64),
        "plan_waypoints": (np.concatenate(plan_waypoints) if plan_waypoints else np.zeros((0, 3))),
    }
    if record_path is not None:
        _record(record_path, scans)
    return TrialResult(row=row, trajectory=trajectory, plans=plans, scans=scans)


def _record(path: str | Path, scans: list[Scan]) -> None:
    from gpnav.ingest.writers import write_bag

    if not scans:
        return
    try:
        write_bag(path, scans, kind="mcap")
    except (OSError, ValueError) as exc:
        raise GpnavError(f"{path}: cannot write the trial's bag ({exc})") from exc
