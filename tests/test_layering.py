"""The library's core stays free of I/O, simulation and plotting libraries, and the CLI's entry
point imports none of the heavy ones, so `gpnav --help` stays instant.

Imports alone prove little (a function can import a heavy module when called), so the core's calls
are run too, in a fresh interpreter, and what they loaded is checked afterwards."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

HEAVY = ("torch", "gpytorch", "rosbags", "open3d", "pybullet", "matplotlib", "scipy")
NOT_IN_CORE = ("rosbags", "pybullet", "matplotlib")


def _loaded(code: str, watch: tuple[str, ...]) -> list[str]:
    """The modules of ``watch`` that are loaded after running ``code`` in a fresh interpreter."""
    code += f"\nimport sys; print(','.join(m for m in {watch!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return [m for m in out.stdout.splitlines()[-1].split(",") if m]


@pytest.mark.parametrize(
    "module",
    [
        "gpnav.mapping.pipeline",
        "gpnav.mapping.sgp",
        "gpnav.mapping.binned",
        "gpnav.mapping.global_map",
        "gpnav.mapping.mosaic",
        "gpnav.traversability.features",
        "gpnav.planning.rrt_star",
        "gpnav.planning.gridsearch",
        "gpnav.planning.global_plan",
        "gpnav.planning.sequence",
        "gpnav.control.diff_drive",
    ],
)
def test_core_imports_no_io_simulation_or_plotting(module: str) -> None:
    assert _loaded(f"import {module}", ("rosbags", "open3d", *NOT_IN_CORE)) == []


@pytest.mark.parametrize(
    ("module", "foreign"),
    [
        ("gpnav.mapping.binned", "gpnav.ingest.preprocess"),  # a map, not a reader
        ("gpnav.mapping.global_map", "gpnav.planning"),  # a map, not a planner
        ("gpnav.evaluation.baselines", "gpnav.evaluation.methods"),  # the table imports them
    ],
)
def test_modules_do_not_reach_across_layers(module: str, foreign: str) -> None:
    loaded = f"[m for m in sys.modules if m.startswith({foreign!r})]"
    code = f"import sys\nimport {module}\nprint(','.join({loaded}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


CALLS = """
import numpy as np
from gpnav.config import GpnavConfig
from gpnav.ingest.scan import Scan
from gpnav.mapping.pipeline import map_scan
from gpnav.planning.rrt_star import plan_path
from gpnav.mapping.pipeline import map_input
from gpnav.planning.writer import write_plan

cfg = GpnavConfig()
cfg.planner.iterations = 200
xy = np.random.default_rng(0).uniform(-5.0, 5.0, (1500, 2))
points = np.column_stack([xy, 0.1 * np.sin(xy[:, 0]) - 0.6])
local_map = map_scan(Scan(points=points, stamp_ns=0, roll=0.0, pitch=0.0), cfg)
plan = plan_path(local_map, (3.0, 1.0), cfg.planner, cfg.robot)
assert plan.ok
local_map.save({out!r} + "/frame.npz")
write_plan({out!r}, plan, local_map, (3.0, 1.0), frame="map", figure=False)
np.savez({out!r} + "/scan.npz", points=points)
map_input({out!r} + "/scan.npz", {out!r} + "/map", cfg, figures=False)
"""


def test_map_scan_and_plan_path_load_no_io_simulation_or_plotting(tmp_path: Path) -> None:
    """What the closed-loop trial calls every step, and the writers of frames and plans without
    figures (a scan file that is not a bag in, JSON and NPZ out), load none of them."""
    assert _loaded(CALLS.format(out=str(tmp_path)), NOT_IN_CORE) == []


def test_cli_entry_point_imports_no_heavy_library() -> None:
    assert _loaded("import gpnav_cli.main", HEAVY) == []
