"""Digests of what gpnav writes, so a change meant to leave behaviour alone can prove it did.

Runs the real commands (``gpnav map``, ``gpnav plan``, ``gpnav trial``) on the sample bag, on
seeded ridged and DEM-like scan sets, and on fixed-seed T1 and T3 trials, and reduces every
array and every row they write to a SHA-256 digest; wall-clock figures and paths are left out.
The digests are bit-exact, so they hold only on the install that recorded them (floating-point
sums differ between BLAS builds and library releases): the record names that install.

    python tests/behaviour_digests.py --record     # rewrite tests/fixtures/behaviour_digests.json
"""

from __future__ import annotations

import argparse
import ast
import csv
import hashlib
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
RECORD = ROOT / "tests" / "fixtures" / "behaviour_digests.json"
PACKAGES = ("numpy", "scipy", "torch", "gpytorch", "open3d-cpu", "pybullet", "rosbags")
# Wall-clock figures, which differ from run to run by nature, and the fit's count of bound
# evaluations, which depends on when its background restart check returns (its values do not).
WALL = re.compile(r"^(timings|times_s|stage_times_s|evaluations|real_time_factor|.*time_s)$")
# A trial's own time_s is simulated time, the same on every run.
TRIAL_WALL = re.compile(r"^(real_time_factor|.+_time_s|.+_time_(total|median)_s)$")
PATHS = {"input", "path", "source", "out", "input_description", "map_dir", "trajectory"}


def install() -> dict[str, str]:
    versions = {}
    for name in PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "absent"
    from threadpoolctl import threadpool_info

    # the BLAS alone: OpenMP joins the list once torch is loaded
    infos = [i for i in threadpool_info() if i.get("user_api") == "blas"]
    blas = sorted({f"{i['internal_api']}:{i.get('architecture')}" for i in infos})
    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "blas": ",".join(blas),
        **versions,
    }


def _digest(value: Any) -> str:
    return hashlib.sha256(value if isinstance(value, bytes) else value.encode()).hexdigest()[:16]


def _clean(value: Any, wall: re.Pattern[str] = WALL) -> Any:
    """``value`` without wall-clock figures and paths, keys sorted."""
    if isinstance(value, dict):
        return {
            k: _clean(v, wall)
            for k, v in sorted(value.items())
            if not wall.match(k) and k not in PATHS
        }
    if isinstance(value, list):
        return [_clean(v, wall) for v in value]
    return value


def _json_digest(value: Any, wall: re.Pattern[str] = WALL) -> str:
    return _digest(json.dumps(_clean(value, wall), sort_keys=True))


def _npz_digests(path: Path, row_wall: re.Pattern[str] = WALL) -> dict[str, str]:
    """One digest per member of an NPZ; JSON members (configuration, fit, row) cleaned first."""
    out = {}
    with np.load(path, allow_pickle=False) as data:
        for name in sorted(data.files):
            array = data[name]
            if array.dtype.kind == "U":
                text = str(array) if array.ndim == 0 else json.dumps(array.tolist())
                try:
                    parsed = json.loads(text)
                except ValueError:
                    try:  # a trial's row is stored as a Python literal
                        parsed = ast.literal_eval(text)
                    except (ValueError, SyntaxError):
                        out[name] = _digest(text)
                        continue
                if isinstance(parsed, dict) and name == "timings":
                    continue
                out[name] = _json_digest(parsed, row_wall)
            else:
                head = f"{array.dtype.str}{array.shape}".encode()
                out[name] = _digest(head + np.ascontiguousarray(array).tobytes())
    return out


def _gpnav(*args: str, cwd: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}  # this checkout's gpnav, whatever is installed
    proc = subprocess.run(
        [sys.executable, "-m", "gpnav_cli", *args], cwd=cwd, env=env, capture_output=True, text=True
    )
    if proc.returncode not in (0, 1):
        raise RuntimeError(f"gpnav {' '.join(args)} failed:\n{proc.stderr}")


def _map_folder(folder: Path) -> dict[str, Any]:
    frames = {p.stem: _npz_digests(p) for p in sorted((folder / "frames").glob("*.npz"))}
    summary = json.loads((folder / "summary.json").read_text())
    return {"frames": frames, "summary": _json_digest(summary)}


def _scan_sets(work: Path) -> list[Path]:
    """Seeded scans of a ridged and a DEM-like terrain, written as NPZ scan folders."""
    from gpnav.evaluation.map_accuracy import scan_set
    from gpnav.ingest.writers import write_npz_scan
    from gpnav.simulation.rugged import dem_like_terrain, ridged_terrain

    folders = []
    for name, make in (("ridged", ridged_terrain), ("dem", dem_like_terrain)):
        folder = work / f"scans-{name}"
        folder.mkdir()
        for scan in scan_set(make(seed=5), 3, seed=11, sensor_height_m=0.8):
            write_npz_scan(folder / f"scan_{scan.index:03d}.npz", scan)
        folders.append(folder)
    return folders


def compute() -> dict[str, Any]:
    """Run the commands in a temporary folder and digest what they wrote."""
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        bag = ROOT / "data" / "sample" / "sample.bag"
        result: dict[str, Any] = {}

        _gpnav("map", str(bag), "--out", "map-sample", "--no-figures", cwd=work)
        result["map-sample"] = _map_folder(work / "map-sample")
        config = work / "sensor.yaml"
        config.write_text("robot: {sensor_height_m: 0.8}\n")
        for folder in _scan_sets(work):
            out = f"map-{folder.name}"
            _gpnav(
                "map", str(folder), "--out", out, "--no-figures", "--config", str(config), cwd=work
            )
            result[out] = _map_folder(work / out)

        _gpnav(
            "plan", "map-sample", "--goal", "3,2", "--out", "plan-sample", "--no-figures", cwd=work
        )
        plan = json.loads((work / "plan-sample" / "plan.json").read_text())
        result["plan-sample"] = _json_digest(plan)
        _gpnav(
            "plan",
            str(bag),
            "--goal",
            "3,2",
            "--frames",
            "::",
            "--out",
            "plans-sample",
            "--no-figures",
            cwd=work,
        )
        plans = work / "plans-sample"
        result["plans-sample"] = {
            str(p.relative_to(plans)): _json_digest(json.loads(p.read_text()))
            for p in sorted(plans.rglob("*.json"))
        }

        for task, seed in (("T1", 0), ("T3", 3)):
            out = work / f"trial-{task}"
            _gpnav(
                "trial",
                "--task",
                task,
                "--n",
                "1",
                "--seed",
                str(seed),
                "--workers",
                "1",
                "--out",
                str(out),
                cwd=work,
            )
            rows = [_clean(row, TRIAL_WALL) for row in _csv_rows(out / "trials.csv")]
            result[f"trial-{task}"] = {
                "rows": _json_digest(rows),
                "trajectories": {
                    p.stem: _npz_digests(p, TRIAL_WALL)
                    for p in sorted((out / "trajectories").glob("*.npz"))
                },
            }
        return result


def _csv_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def record() -> dict[str, Any]:
    return {"install": install(), "digests": compute()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--record", action="store_true", help=f"rewrite {RECORD.name}")
    args = parser.parse_args()
    data = record()
    text = json.dumps(data, indent=1, sort_keys=True) + "\n"
    if args.record:
        RECORD.parent.mkdir(parents=True, exist_ok=True)
        RECORD.write_text(text)
        print(f"wrote {RECORD}")
    else:
        print(text)


if __name__ == "__main__":
    main()
