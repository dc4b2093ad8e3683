"""The library's core stays free of I/O, simulation and plotting libraries, and the CLI's entry
point imports none of the heavy ones, so `gpnav --help` stays instant."""

from __future__ import annotations

import subprocess
import sys

import pytest

HEAVY = ("torch", "gpytorch", "rosbags", "open3d", "pybullet", "matplotlib", "scipy")


def _imported(modules: str, watch: tuple[str, ...]) -> list[str]:
    code = (
        f"import sys; import {modules}; print(','.join(m for m in {watch!r} if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return [m for m in out.stdout.strip().split(",") if m]


@pytest.mark.parametrize(
    "module",
    [
        "gpnav.mapping.pipeline",
        "gpnav.mapping.sgp",
        "gpnav.mapping.mosaic",
        "gpnav.traversability.features",
        "gpnav.planning.rrt_star",
        "gpnav.planning.sequence",
        "gpnav.control.diff_drive",
    ],
)
def test_core_imports_no_io_simulation_or_plotting(module: str) -> None:
    assert _imported(module, ("rosbags", "open3d", "pybullet", "matplotlib")) == []


def test_cli_entry_point_imports_no_heavy_library() -> None:
    assert _imported("gpnav_cli.main", HEAVY) == []
