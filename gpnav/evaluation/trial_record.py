"""What a closed-loop trial records as it runs, and the result it makes of it: the metrics row
(one line of trials.csv), the trajectory at the control rate and every plan."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gpnav.config import RobotProfile
from gpnav.evaluation.methods import MethodStep
from gpnav.evaluation.metrics import trajectory_metrics
from gpnav.ingest.scan import Scan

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


class TrialRecord:
    """The logs of one trial: the trajectory each control period, each plan and look, the time
    spent in each stage, and (``keep_scans``) the scans."""

    def __init__(self, keep_scans: bool) -> None:
        self.wall0 = time.perf_counter()
        self.keep_scans = keep_scans
        self.log: dict[str, list[float]] = {k: [] for k in TRAJECTORY_KEYS}
        self.plan_t: list[float] = []
        self.plan_status: list[str] = []
        self.plan_waypoints: list[np.ndarray] = []
        self.map_times: list[float] = []
        self.plan_times: list[float] = []
        self.scans: list[Scan] = []
        self.stage = {"physics": 0.0, "sensing": 0.0}
        self.looks = 0  # scans between plans that kept the path

    @property
    def scan_count(self) -> int:
        """Scans taken so far: one per plan and per look that kept the path."""
        return len(self.plan_t) + self.looks

    def period(self, values: tuple[float, ...]) -> None:
        """One control period's values, in the order of ``TRAJECTORY_KEYS``."""
        for key, value in zip(TRAJECTORY_KEYS, values, strict=True):
            self.log[key].append(float(value))

    def scan(self, scan: Scan) -> None:
        if self.keep_scans:
            self.scans.append(scan)

    def times(self, step: MethodStep) -> None:
        """A method step's map and plan times."""
        self.map_times.append(step.map_time_s)
        self.plan_times.append(step.plan_time_s)

    def plan(self, now: float, status: str, waypoints: np.ndarray) -> None:
        """A plan at ``now``: its status and its waypoints (M, 3, fixed frame; none on failure)."""
        self.plan_t.append(now)
        self.plan_status.append(status)
        self.plan_waypoints.append(waypoints)

    def result(
        self,
        end_reason: str,
        goal: np.ndarray,
        robot: RobotProfile,
        start_xy: tuple[float, float],
        yaw0: float,
    ) -> TrialResult:
        """The trial's metrics row, trajectory arrays and plans."""
        trajectory = {k: np.asarray(v, dtype=np.float64) for k, v in self.log.items()}
        wall_s = time.perf_counter() - self.wall0
        metrics = trajectory_metrics(
            trajectory["t"],
            np.column_stack([trajectory["x"], trajectory["y"], trajectory["z"]]),
            trajectory["roll"],
            trajectory["pitch"],
            robot,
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
            "final_goal_distance_m": float(np.hypot(*(final - goal))),
            "map_time_total_s": float(np.sum(map_times)),
            "map_time_median_s": float(np.median(map_times)) if map_times else math.nan,
            "plan_time_total_s": float(np.sum(plan_times)),
            "plan_time_median_s": float(np.median(plan_times)) if plan_times else math.nan,
            "physics_time_s": self.stage["physics"],
            "sensing_time_s": self.stage["sensing"],
            "wall_time_s": wall_s,
            "real_time_factor": metrics["time_s"] / wall_s if wall_s > 0 else math.nan,
            "start_x": start_xy[0],
            "start_y": start_xy[1],
            "start_yaw": yaw0,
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
