"""The frame step as a chain of stages: the runner's checks, the chain's order, one stage alone."""

from __future__ import annotations

import numpy as np
import pytest

import gpnav.ingest.preprocess as preprocess_module
from gpnav.config import GpnavConfig, merge
from gpnav.mapping import stages
from gpnav.mapping.chain import Frame, Stage, chain_timings, describe_chain, run_chain, stage
from gpnav.mapping.pipeline import grid_geometry, map_scan
from gpnav.mapping.sgp import SGPElevationMap
from gpnav.mapping.stages import FRAME_CHAIN, MAP_STAGES
from gpnav.simulation.sample import sample_terrain

CFG = GpnavConfig()


def _frame(cfg: GpnavConfig = CFG) -> Frame:
    return Frame(cfg, grid_geometry(cfg), SGPElevationMap(cfg.sgp))


@pytest.mark.parametrize(
    ("chain", "seeds"),
    [(FRAME_CHAIN, {"scan"}), (MAP_STAGES, {"points", "viewed", "known_drops", "pending"})],
)
def test_each_stage_reads_what_an_earlier_one_wrote_and_writes_its_own(chain, seeds) -> None:
    written = set(seeds)
    for step in chain:
        assert set(step.reads) <= written, step.name
        assert not set(step.writes) & written, step.name  # no name is written twice
        written |= set(step.writes)
        assert step.summary and step.summary.endswith("."), step.name
    assert "local_map" in written


def test_the_stages_docstring_is_the_chain_rendered() -> None:
    assert describe_chain(FRAME_CHAIN) in stages.__doc__


def test_run_chain_checks_what_a_stage_reads_and_writes_and_times_it() -> None:
    @stage(reads=("a",), writes=("b",), timing="fit")
    def double(frame: Frame) -> None:
        """Doubles a."""
        frame["b"] = 2 * frame["a"]

    @stage(reads=("a",), writes=("c",))
    def strays(frame: Frame) -> None:
        """Writes what it does not declare."""
        frame["c"] = frame["d"] = 0

    assert isinstance(double, Stage) and double.summary == "Doubles a."
    frame = _frame()
    with pytest.raises(ValueError, match="reads a"):
        run_chain([double], frame)
    frame["a"] = 3
    run_chain([double], frame)
    assert frame["b"] == 6 and frame.times_s["double"] >= 0
    assert chain_timings([double], frame) == {"fit": frame.times_s["double"]}
    with pytest.raises(ValueError, match="undeclared"):
        run_chain([strays], frame)


def test_a_stage_runs_alone_on_the_layers_it_reads() -> None:
    frame = _frame()
    shape = frame.geometry.shape
    drop = np.zeros(shape, dtype=bool)
    drop[25, 25] = True
    frame["drop"], frame["unseen"] = drop, np.zeros(shape, dtype=bool)
    stages.reach(frame)
    reach_m = 0.5 * np.hypot(CFG.robot.length_m, CFG.robot.width_m) + CFG.grid.resolution_m
    xs, ys = frame.geometry.cell_centres()
    centre = np.hypot(xs - xs[25, 25], ys - ys[25, 25])
    assert frame["reach"][centre <= reach_m - CFG.grid.resolution_m].all()
    assert not frame["reach"][centre > reach_m + CFG.grid.resolution_m].any()


def test_unseen_ground_that_joins_a_drop_keeps_the_robot_as_far_off_as_the_drop() -> None:
    # A ditch seen at one end (a drop) runs on into the blind disc as unseen ground; an unseen
    # blob apart from it is a blind spot on ground seen all round, and gets a cell.
    frame = _frame(merge(CFG, {"preprocess": {"unseen_reach": True}}))
    shape = frame.geometry.shape
    drop, unseen = np.zeros(shape, dtype=bool), np.zeros(shape, dtype=bool)
    drop[10:14, 20:24] = True
    unseen[14:22, 20:24] = True  # the ditch's hidden part, touching the drop
    unseen[35:37, 35:37] = True  # a blind spot of its own
    frame["drop"], frame["unseen"] = drop, unseen
    stages.reach(frame)
    res = CFG.grid.resolution_m
    reach_m = 0.5 * np.hypot(CFG.robot.length_m, CFG.robot.width_m)
    below = int(np.floor(reach_m / res))
    assert frame["reach"][21 + below, 22]  # the hidden end of the ditch widened as the drop
    assert frame["reach"][37, 36] and not frame["reach"][38 + 1, 36]  # the blind spot: a cell
    plain = _frame()
    plain["drop"], plain["unseen"] = drop, unseen
    stages.reach(plain)
    assert not plain["reach"][21 + below, 22]  # without: a cell round all unseen ground


def test_a_stage_swapped_changes_only_what_follows_from_it(make_scan) -> None:
    cfg = merge(CFG, {"sgp": {"standing_start": False}})
    scan = make_scan(sample_terrain(), 1.0, 2.0, 0.3, 0.05, -0.08)

    @stage(reads=("drop", "unseen"), writes=("reach",), timing="traversability")
    def no_reach(frame: Frame) -> None:
        """Nothing is out of reach."""
        frame["reach"] = np.zeros(frame.geometry.shape, dtype=bool)

    frames = []
    for chain in (FRAME_CHAIN, [no_reach if s is stages.reach else s for s in FRAME_CHAIN]):
        frame = Frame(cfg, grid_geometry(cfg), SGPElevationMap(cfg.sgp), pose=scan.pose)
        frame["scan"] = scan
        run_chain(chain, frame)
        frames.append(frame)
    assert set(frames[1].times_s) == {s.name for s in FRAME_CHAIN} - {"reach"} | {"no_reach"}
    assert not frames[1]["local_map"]["negative_obstacle"].any()
    np.testing.assert_array_equal(frames[0]["expected"], frames[1]["expected"])


def test_map_scan_levels_the_raw_scan_once(make_scan, monkeypatch) -> None:
    calls = []
    original = preprocess_module.levelling_rotation

    def counted(roll: float, pitch: float) -> np.ndarray:
        calls.append((roll, pitch))
        return original(roll, pitch)

    monkeypatch.setattr(preprocess_module, "levelling_rotation", counted)
    scan = make_scan(sample_terrain(), 1.0, 2.0, 0.3, 0.05, -0.08)
    local_map = map_scan(scan, CFG)
    assert calls == [(0.05, -0.08)]
    assert {"preprocess", "fit", "predict", "traversability", "total"} == set(local_map.timings_s)
