"""Kill ``gpnav map`` with SIGKILL at seeded random moments, rerun it, and check that the rerun
finishes what the killed run began: every frame's .npz and PNG panel, no temporary left behind,
and layers equal to an uninterrupted run's.

Run: python benchmarks/kill_resume.py [--kills 9] [--seed 0]
(about 30 s a kill on the 2-core machine: the sample bag's 4 frames, with --figures)
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import common
import numpy as np

ROOT = common.ROOT
INPUT = ROOT / "data" / "sample" / "sample.bag"


def _map(out: Path) -> subprocess.Popen:
    cmd = [sys.executable, "-m", "gpnav_cli", "map", str(INPUT), "--out", str(out), "--figures"]
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        cmd, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
    )


def _state(out: Path) -> tuple[int, int, int]:
    """(.npz frames, .png panels, temporary files) in ``out``."""
    frames = out / "frames"
    files = list(frames.iterdir()) if frames.is_dir() else []
    files += list(out.iterdir()) if out.is_dir() else []
    temps = sum(1 for p in files if p.name.startswith(".") and ".tmp" in p.name)
    npz = sum(1 for p in files if p.name.startswith("frame_") and p.suffix == ".npz")
    png = sum(1 for p in files if p.name.startswith("frame_") and p.suffix == ".png")
    return npz, png, temps


def _layers_equal(a: Path, b: Path) -> bool:
    from gpnav.mapping.local_map import LAYERS, LocalMap

    for fa in sorted((a / "frames").glob("frame_*.npz")):
        ma, mb = LocalMap.load(fa), LocalMap.load(b / "frames" / fa.name)
        if not all(np.array_equal(ma[k], mb[k]) for k in LAYERS):
            return False
    return True


def main() -> int:
    parser = common.parser(__doc__)
    parser.add_argument("--kills", type=int, default=9, help="how many runs to kill")
    parser.add_argument("--seed", type=int, default=0, help="seed of the moments to kill at")
    args, record = common.start(__file__, __doc__, parser)
    rng = np.random.default_rng(args.seed)
    work = Path(tempfile.mkdtemp(prefix="gpnav-kill-"))
    base = work / "base"
    with common.Stopwatch() as full:
        failed = _map(base).wait() != 0
    if failed:
        print("the uninterrupted run failed")
        return 1
    full_s = full.s
    n_frames = _state(base)[0]
    record.note(f"uninterrupted run: {n_frames} frames with panels in {full_s:.1f} s")
    ok, rows = 0, []
    for k in range(args.kills):
        out = work / f"kill{k}"
        delay = float(rng.uniform(0.3, 0.95)) * full_s
        proc = _map(out)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        killed = _state(out)
        rerun = _map(out)
        _, err = rerun.communicate()
        after = _state(out)
        complete = after == (n_frames, n_frames, 0)
        equal = rerun.returncode == 0 and complete and _layers_equal(base, out)
        ok += equal
        rows.append([k, round(delay, 1), *killed, rerun.returncode, *after, equal])
        print(
            f"kill {k} at {delay:5.1f} s: left {killed[0]} npz, {killed[1]} png, {killed[2]} "
            f"temporaries; rerun exit {rerun.returncode}: {after[0]} npz, {after[1]} png, "
            f"{after[2]} temporaries; layers equal to the uninterrupted run: {equal}"
            + (f" ({err.decode().strip()[:200]})" if rerun.returncode else "")
        )
    record.table(
        "kills: what each left, what its rerun left, and whether the layers equal an uninterrupted "
        "run's",
        [
            "kill",
            "at s",
            "left npz",
            "left png",
            "left temporaries",
            "rerun exit",
            "npz",
            "png",
            "temporaries",
            "layers equal",
        ],
        rows,
        show=False,
    )
    record.note(f"{ok} of {args.kills} killed runs finished whole on rerun")
    record.write()
    return 0 if ok == args.kills else 1


if __name__ == "__main__":
    sys.exit(main())
