"""Per-trial metrics of Table I and their summary over trials.

Roll and pitch: the paper reports a "maximum average" without defining it; gpnav reports, per
trial, the maximum of |angle| over the trajectory, and over trials the mean and std of that.
Path length is the 3D length of the base's trajectory (as the oracle's ``length_m``), also given
planar; v_avg is the 3D path length over the trial time.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gpnav.config import RobotProfile


def trajectory_metrics(
    t_s: np.ndarray,
    xyz_m: np.ndarray,
    roll_rad: np.ndarray,
    pitch_rad: np.ndarray,
    robot: RobotProfile,
) -> dict[str, float]:
    """Length, speed and attitude metrics of one trajectory sampled at times ``t_s`` (N,)."""
    t_s = np.asarray(t_s, float)
    xyz_m = np.asarray(xyz_m, float)
    steps = np.diff(xyz_m, axis=0)
    length = float(np.linalg.norm(steps, axis=1).sum()) if len(steps) else 0.0
    length_2d = float(np.linalg.norm(steps[:, :2], axis=1).sum()) if len(steps) else 0.0
    duration = float(t_s[-1] - t_s[0]) if len(t_s) > 1 else 0.0
    dt = np.diff(t_s)
    roll = np.abs(np.asarray(roll_rad, float))
    pitch = np.abs(np.asarray(pitch_rad, float))
    return {
        "time_s": duration,
        "path_length": length,
        "path_length_2d": length_2d,
        "v_avg": length / duration if duration > 0 else 0.0,
        "max_roll": float(roll.max()) if roll.size else 0.0,
        "max_pitch": float(pitch.max()) if pitch.size else 0.0,
        "time_over_roll_limit_s": float(dt[roll[1:] > robot.roll_limit_rad].sum()),
        "time_over_pitch_limit_s": float(dt[pitch[1:] > robot.pitch_limit_rad].sum()),
    }


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float | np.integer | np.floating) and not isinstance(v, bool)


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Success rate and mean / std (population) of every numeric column over ``rows``.

    Also the same statistics over the successful trials only (``*_success``), since the paper's
    means describe trials that reached the goal.
    """
    out: dict[str, Any] = {"trials": len(rows)}
    if not rows:
        return out
    success = [bool(r["success"]) for r in rows]
    out["success_rate"] = float(np.mean(success))
    out["end_reasons"] = {
        k: sum(r["end_reason"] == k for r in rows) for k in sorted({r["end_reason"] for r in rows})
    }
    keys = [k for k in rows[0] if k not in ("trial", "seed", "success") and _is_number(rows[0][k])]
    for subset, suffix in (
        (rows, ""),
        ([r for r, s in zip(rows, success, strict=True) if s], "_success"),
    ):
        stats = {}
        for k in keys:
            v = np.array([float(r[k]) for r in subset], float)
            v = v[np.isfinite(v)]
            stats[k] = (
                {"mean": float(v.mean()), "std": float(v.std()), "n": int(v.size)}
                if v.size
                else {"mean": math.nan, "std": math.nan, "n": 0}
            )
        out["metrics" + suffix] = stats
    return out
