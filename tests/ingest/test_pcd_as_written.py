"""PCDs as other tools write them: a binary data section longer than the header declares is read
as PCL reads it (the declared points, one warning with the byte count); a shorter one and a cloud
of no points are refused in one line."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gpnav.errors import InputError, InputWarning
from gpnav.ingest.files import read_pcd
from gpnav_cli.main import app

FIELDS = b"FIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"


def _header(width: int, height: int = 1, points: int | None = None) -> bytes:
    points = width * height if points is None else points
    return (
        b"# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        + FIELDS
        + f"WIDTH {width}\nHEIGHT {height}\nVIEWPOINT 0 0 0 1 0 0 0\n".encode()
        + f"POINTS {points}\nDATA binary\n".encode()
    )


def _points(n: int) -> np.ndarray:
    return np.random.default_rng(3).uniform(-5, 5, (n, 4)).astype(np.float32)


def test_binary_data_longer_than_declared_reads_the_declared_points(tmp_path: Path) -> None:
    cloud = _points(213)
    path = tmp_path / "long.pcd"
    path.write_bytes(_header(213) + cloud.tobytes() + bytes(3918))
    with pytest.warns(InputWarning) as caught:
        scan = read_pcd(path)
    assert len(caught) == 1
    message = str(caught[0].message)
    assert str(path) in message and "7326 bytes" in message and "3918 more" in message
    assert np.array_equal(scan.points, cloud[:, :3].astype(np.float64))


def test_binary_data_shorter_than_declared_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "short.pcd"
    path.write_bytes(_header(213) + _points(200).tobytes())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"short\.pcd: PCD data holds 3200 bytes"):
            read_pcd(path)


@pytest.mark.parametrize("height", [0, 1])
def test_a_cloud_of_no_points_says_so(tmp_path: Path, height: int) -> None:
    path = tmp_path / "empty.pcd"
    path.write_bytes(_header(0, height))
    with pytest.raises(InputError, match=r"empty\.pcd: PCD holds no points"):
        read_pcd(path)


def test_the_cli_warns_once_and_reads(tmp_path: Path) -> None:
    path = tmp_path / "long.pcd"
    path.write_bytes(_header(300) + _points(300).tobytes() + bytes(100))
    result = CliRunner().invoke(app, ["info", str(path)])
    assert result.exit_code == 0, result.output
    warnings_ = [ln for ln in result.stderr.splitlines() if ln.startswith("gpnav: warning:")]
    assert len(warnings_) == 1 and "100 more" in warnings_[0], result.stderr
    empty = tmp_path / "empty.pcd"
    empty.write_bytes(_header(0))
    result = CliRunner().invoke(app, ["info", str(empty)])
    assert result.exit_code == 2 and "no points" in result.stderr
