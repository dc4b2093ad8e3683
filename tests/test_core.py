"""Grid geometry, configuration, atomic writes and the local-map file."""

from __future__ import annotations

import numpy as np
import pytest

from gpnav.config import GpnavConfig, load_config, robot_profile
from gpnav.errors import ConfigError, InputError
from gpnav.grid import GridGeometry
from gpnav.mapping.local_map import LAYERS, LocalMap


def test_centred_grid_has_the_robot_in_the_middle():
    g = GridGeometry.centred(10.0, 10.0, 0.2)
    assert g.shape == (50, 50)
    assert g.origin_xy == pytest.approx((-4.9, -4.9))
    rc = g.world_to_cell(np.array([[0.01, 0.01], [-4.9, 4.9]]))
    assert rc.tolist() == [[25, 25], [49, 0]]
    xy = g.cell_to_world(np.array([49, 0]))
    assert xy == pytest.approx([-4.9, 4.9])
    assert g.contains(np.array([[0, 0], [5.1, 0]])).tolist() == [True, False]


def test_config_overlays_and_rejects_unknown_keys(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("robot:\n  name: jackal\nplanner:\n  iterations: 50\n")
    cfg = load_config(f, overrides={"planner": {"seed": 3}})
    assert cfg.robot == robot_profile("jackal")
    assert (cfg.planner.iterations, cfg.planner.seed) == (50, 3)
    f.write_text("planner:\n  iteratoins: 50\n")
    with pytest.raises(ConfigError, match="iteratoins"):
        load_config(f)
    t = tmp_path / "c.toml"
    t.write_text("[sgp]\ninducing_points = 'many'\n")
    with pytest.raises(ConfigError, match="inducing_points"):
        load_config(t)
    assert GpnavConfig().planner.coll_max == 3


def test_local_map_round_trip_and_bad_files(tmp_path):
    g = GridGeometry.centred(2.0, 1.0, 0.2)
    rng = np.random.default_rng(0)
    layers = {k: rng.random(g.shape).astype(np.float32) for k in LAYERS}
    m = LocalMap(
        g, layers, stamp_ns=5, frame_index=2, pose=np.arange(6.0), hyperparameters={"l": 1.0}
    )
    m.save(tmp_path / "f.npz")
    back = LocalMap.load(tmp_path / "f.npz")
    assert back.geometry == g
    assert back.stamp_ns == 5 and back.frame_index == 2
    np.testing.assert_array_equal(back["slope"], layers["slope"])
    np.testing.assert_array_equal(back.pose, np.arange(6.0))
    assert not list(tmp_path.glob("*.tmp*"))
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(InputError, match="not a gpnav map"):
        LocalMap.load(tmp_path / "other.npz")


def test_an_output_that_cannot_be_written_is_an_output_error(tmp_path):
    from gpnav.atomic import write_json
    from gpnav.errors import OutputError

    (tmp_path / "afile").write_text("x")
    with pytest.raises(OutputError, match="afile/sub/s.json: cannot write here"):
        write_json(tmp_path / "afile" / "sub" / "s.json", {"a": 1})
    assert (tmp_path / "afile").read_text() == "x"
