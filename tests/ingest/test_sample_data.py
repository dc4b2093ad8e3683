"""The committed sample data is what the generator makes, in every format."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from gpnav.ingest.sources import open_source
from gpnav.simulation.sample import SAMPLE_POSES, sample_scans, write_sample

SAMPLE = Path(__file__).resolve().parents[2] / "data" / "sample"
INPUTS = ["sample.bag", "sample_mcap", "pcd", "npz"]


@pytest.fixture(scope="module")
def generated() -> list:
    return sample_scans()


@pytest.mark.parametrize("name", INPUTS)
def test_committed_files_hold_the_generated_points(generated, name):
    read = list(open_source(SAMPLE / name).scans())
    assert len(read) == len(SAMPLE_POSES)
    for r, g in zip(read, generated, strict=True):
        assert np.array_equal(r.points, g.points)
        assert (r.roll, r.pitch) == pytest.approx((g.roll, g.pitch), abs=1e-9)


def test_generator_is_deterministic_and_small(tmp_path, generated):
    write_sample(tmp_path / "again")
    again = list(open_source(tmp_path / "again" / "npz").scans())
    assert all(np.array_equal(a.points, g.points) for a, g in zip(again, generated, strict=True))
    size = sum(f.stat().st_size for f in SAMPLE.rglob("*") if f.is_file())
    assert size < 5 * 1024 * 1024
    assert all(abs(g.roll) > 0.01 and abs(g.pitch) > 0.01 for g in generated)
