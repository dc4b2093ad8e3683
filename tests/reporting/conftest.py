"""Synthetic run folders in the formats `gpnav trial`, `gpnav map` and `gpnav plan` write."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LocalMap
from gpnav.runs.tables import FIRST_COLUMNS

COLUMNS = [  # as the runner writes trials.csv: its first columns, then the rest
    *FIRST_COLUMNS,
    "method",
    "localization",
    "map_time_median_s",
    "plan_time_median_s",
    "physics_time_s",
    "map_time_total_s",
]


def write_trial_run(
    folder: Path,
    env: str,
    task: str,
    start: tuple[float, float],
    goal: tuple[float, float],
    methods: dict[str, list[bool]],
    seed: int = 0,
    trajectories: bool = True,
) -> list[dict]:
    """A trial folder with one row per (method, success flag); returns the rows written."""
    rng = np.random.default_rng(seed)
    rows, trial = [], 0
    (folder / "trajectories").mkdir(parents=True, exist_ok=True)
    for method, flags in methods.items():
        for success in flags:
            n = 200
            t = np.linspace(0.0, 40.0, n)
            s = np.linspace(0.0, 1.0 if success else 0.5, n)
            x = start[0] + s * (goal[0] - start[0]) + 0.5 * np.sin(6 * s + trial)
            y = start[1] + s * (goal[1] - start[1])
            roll = 0.05 * rng.standard_normal(n)
            pitch = 0.08 * np.sin(t / 3 + trial)
            v = 0.4 + 0.05 * rng.standard_normal(n)
            if trajectories:
                np.savez(
                    folder / "trajectories" / f"trial_{trial:03d}.npz",
                    t=t,
                    x=x,
                    y=y,
                    z=np.zeros(n),
                    roll=roll,
                    pitch=pitch,
                    yaw=np.zeros(n),
                    v=v,
                    w=np.zeros(n),
                )
            length = float(np.hypot(np.diff(x), np.diff(y)).sum())
            rows.append(
                {
                    "trial": trial,
                    "seed": seed + trial,
                    "method": method,
                    "localization": "gt",
                    "success": success,
                    "end_reason": "goal" if success else "stuck",
                    "time_s": 40.0,
                    "v_avg": length / 40.0,
                    "path_length": length,
                    "max_roll": float(np.abs(roll).max()),
                    "max_pitch": float(np.abs(pitch).max()),
                    "replans": 3,
                    "map_time_median_s": 0.05 + 0.01 * trial,
                    "plan_time_median_s": 0.02,
                    "physics_time_s": 3.0 + trial,
                    "map_time_total_s": 1.0 + 0.2 * trial,
                }
            )
            trial += 1
    with open(folder / "trials.csv", "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    (folder / "summary.json").write_text(
        json.dumps(
            {
                "env": env,
                "task": task,
                "start": list(start),
                "goal": list(goal),
                "method": ",".join(methods),
                "localization": "gt",
                "gpnav_version": "0.1.0",
                "oracle_length_m": float(np.hypot(goal[0] - start[0], goal[1] - start[1])),
                "config": {"robot": {"roll_limit_rad": 0.524, "pitch_limit_rad": 0.785}},
            }
        )
    )
    return rows


def write_map_run(folder: Path, frames: int = 2) -> None:
    """A map folder with ``frames`` synthetic frames (a ridge across the map) and a summary."""
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    xs, ys = g.cell_centres()
    elevation = 0.8 * np.exp(-((xs - 2.0) ** 2) / 0.5)
    slope = np.abs(np.gradient(elevation, 0.2, axis=1))
    variance = 1e-4 + 0.05 * (np.hypot(xs, ys) > 4.5)
    tau = np.clip(slope / 0.436, 0, 1)
    tau[np.sqrt(variance) > 0.15] = 1.0
    layers = {
        "elevation": elevation,
        "variance": variance,
        "slope": np.arctan(slope),
        "flatness": np.arctan(slope) * 0.9,
        "step_height": elevation * 0.3,
        "traversability": tau,
    }
    for k in range(frames):
        LocalMap(
            g,
            layers,
            frame_index=k,
            pose=np.array([k * 0.5, 0, 0, 0, 0, 0.1]),
            timings_s={"fit": 0.03 + 0.001 * k, "predict": 0.01, "total": 0.05},
        ).save(folder / "frames" / f"frame_{k:06d}.npz")
    (folder / "summary.json").write_text(
        json.dumps(
            {
                "gpnav_version": "0.1.0",
                "input": "synthetic",
                "frame_count": frames,
                "stage_times_s": {"fit": {"median_s": 0.03, "p95_s": 0.031, "frames": frames}},
            }
        )
    )


@pytest.fixture
def synthetic_reports(tmp_path: Path) -> Path:
    """reports/ with two trial runs (env A with gp-rrt, grid-rrt and oracle; env B without
    trajectories) and one map run."""
    root = tmp_path / "reports"
    write_trial_run(
        root / "trial-A-T1",
        "A",
        "T1",
        (-8.0, 8.0),
        (0.0, -4.0),
        {"gp-rrt": [True, True, False], "grid-rrt": [True, False, False], "oracle": [True, True]},
    )
    write_trial_run(
        root / "trial-B-T3",
        "B",
        "T3",
        (-7.0, -7.0),
        (10.0, 18.0),
        {"gp-rrt": [True, True]},
        seed=5,
        trajectories=False,
    )
    write_map_run(root / "map-synthetic")
    return root
