"""Mutation fuzz: hundreds of damaged and hostile inputs of every kind gpnav reads, built from the
sample data by a seeded generator (``fuzz_corpus``), each either read or refused with an
``InputError``; any other exception fails. A few through the real CLI: exit 2 and one line."""

from __future__ import annotations

import traceback
from collections import Counter
from pathlib import Path

import pytest
from fuzz_corpus import build_bases, mutated_inputs, read_input, small_config
from typer.testing import CliRunner

from gpnav_cli.main import app

N_INPUTS = 330  # 30 of each of the 11 base kinds
MAP_EVERY = 6  # map_scan (the expensive part) on every 6th input


@pytest.fixture(scope="module")
def bases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    return build_bases(tmp_path_factory.mktemp("bases"))


def test_every_mutated_input_is_read_or_refused_with_an_input_error(bases, tmp_path):
    cfg = small_config()
    outcomes: Counter[str] = Counter()
    by_base: dict[str, Counter[str]] = {}
    crashes = []
    for i, mutant in enumerate(mutated_inputs(bases, tmp_path, N_INPUTS, seed=15)):
        try:
            outcome = read_input(mutant.path, cfg, map_frames=i % MAP_EVERY == 0)
        except Exception as exc:  # the test's verdict: anything but InputError is a failure
            where = traceback.extract_tb(exc.__traceback__)[-1]
            crashes.append(
                f"{mutant.base} / {mutant.mutation}: {exc!r} at {where.filename}:{where.lineno}"
            )
            continue
        outcomes[outcome] += 1
        by_base.setdefault(mutant.base, Counter())[outcome] += 1
    assert not crashes, "\n".join(crashes)
    assert sum(outcomes.values()) == N_INPUTS
    assert len(by_base) == len(bases)  # every kind of input was mutated
    # Both outcomes happen: a flipped byte in point data is read, a broken header is refused.
    assert outcomes["accepted"] >= 30 and outcomes["input-error"] >= 100, outcomes


def _one_line(result) -> str:
    assert result.exit_code == 2, (result.exit_code, result.output)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("gpnav: error: ") and "Traceback" not in result.output
    return lines[0]


def test_refused_inputs_and_bad_arguments_through_the_cli(bases, tmp_path):
    runner = CliRunner()
    refused = []
    for mutant in mutated_inputs(bases, tmp_path / "m", 40, seed=3):
        if read_input(mutant.path) == "input-error":
            refused.append(mutant.path)
    assert len(refused) >= 5
    for path in refused[:5]:
        assert str(path) in _one_line(runner.invoke(app, ["info", str(path)]))
    out = str(tmp_path / "out")
    bad_config = tmp_path / "bad.yaml"
    bad_config.write_text("grid: {width_m: 0}\n")
    sample = str(bases["npz"])
    cases = [
        (["map", sample, "--out", out, "--frames", "a:b"], "frames must be START:STOP:STEP"),
        (["map", sample, "--out", out, "--config", str(bad_config)], "grid.width_m: must be > 0"),
        (["plan", sample, "--goal", "nan,0", "--out", out], "--goal must be two finite numbers"),
        (["plan", sample, "--goal", "1,1", "--seed", "-1"], "'--seed'"),
        (["trial", "--task", "T1", "--n", "0"], "'--n'"),
        (["trial", "--task", "T1", "--localization", "aloam"], "trial.localization"),
        (["info", sample, "--max-frames", "-1"], "'--max-frames'"),
        (["map"], "Missing argument"),
        (["frobnicate"], "No such command"),
    ]
    for args, needle in cases:
        assert needle in _one_line(runner.invoke(app, args)), args
