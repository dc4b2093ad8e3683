"""Fuzz the CLI in-process with damaged inputs, hostile arguments and hostile configurations.

Builds a seeded corpus of mutated inputs of every kind gpnav reads (``tests/ingest/fuzz_corpus``:
byte flips, truncations, zeroed, duplicated and random ranges, hostile header fields and array
contents, from the sample data), runs each through ``gpnav info`` (and every 5th through
``gpnav map``), then runs hostile arguments and configuration files through ``gpnav map``,
``plan``, ``trial``, ``info``, ``report``, ``mosaic`` and ``export``, with typer's CliRunner
on ``gpnav_cli.main.app``.
Every run is one of: accepted (exit 0, or 1 for a plan without a path), exit 2 with one line on
stderr, or anything else (a traceback, another exit code, several lines): the last must be 0.

Run: python benchmarks/fuzz_inputs.py [--inputs 500] [--seed 0]
"""

from __future__ import annotations

import math
import shutil
import sys
import tempfile
from collections import Counter
from pathlib import Path

import common
import numpy as np

sys.path.insert(0, str(common.ROOT / "tests" / "ingest"))

from fuzz_corpus import build_bases, mutated_inputs  # noqa: E402
from typer.testing import CliRunner  # noqa: E402

from gpnav.config import LIMITS  # noqa: E402
from gpnav_cli.main import app  # noqa: E402

ACCEPTED, ONE_LINE, OTHER = "accepted", "exit 2, one line", "anything else"

SMALL = """grid: {width_m: 4.0, height_m: 4.0}
sgp: {inducing_points: 16, iterations: 4, max_points: 300}
preprocess: {memory_scans: 0}
"""


def classify(result, plan: bool = False) -> str:
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        return OTHER
    if result.exit_code == 0 or (plan and result.exit_code == 1):
        return ACCEPTED
    lines = result.stderr.strip().splitlines()
    if result.exit_code == 2 and len(lines) == 1 and lines[0].startswith("gpnav: error: "):
        return ONE_LINE
    return OTHER


def _describe(result) -> str:
    exc = result.exception
    tail = (result.stderr or "").strip().splitlines()[-3:]
    return f"exit {result.exit_code}, {type(exc).__name__ if exc else ''}: {' | '.join(tail)}"


def fuzz_inputs(work: Path, n: int, seed: int, runner: CliRunner, details: list[str]) -> Counter:
    bases = build_bases(work / "bases")
    config = work / "small.yaml"
    config.write_text(SMALL)
    counts: Counter[str] = Counter()
    for i, mutant in enumerate(mutated_inputs(bases, work / "inputs", n, seed)):
        runs = [(["info", str(mutant.path)], False)]
        if i % 5 == 0:
            out = work / "maps" / f"m{i}"
            runs.append(
                (["map", str(mutant.path), "--out", str(out), "--config", str(config)], False)
            )
        outcome = ACCEPTED
        for args, plan in runs:
            result = runner.invoke(app, args)
            got = classify(result, plan)
            if got == OTHER:
                details.append(
                    f"{mutant.base} / {mutant.mutation} / {args[0]}: {_describe(result)}"
                )
            if got != ACCEPTED:
                outcome = got if outcome != OTHER else OTHER
        counts[outcome] += 1
    return counts


def _yaml_value(value: object) -> str:
    if isinstance(value, float) and math.isnan(value):
        return ".nan"
    if isinstance(value, float) and math.isinf(value):
        return ".inf" if value > 0 else "-.inf"
    if isinstance(value, str):
        return repr(value)
    return str(value).replace("True", "true")


def config_cases(work: Path, rng: np.random.Generator) -> list[tuple[str, Path]]:
    """One hostile value for every numeric key, plus hostile structures and files."""
    cases = []
    for key, limit in LIMITS.items():
        section, name = key.split(".")
        candidates = [
            -1,
            0,
            float("nan"),
            float("inf"),
            -float("inf"),
            1e30,
            limit.high * 10 + 1,
            limit.low - 1,
            "x",
            [1],
            True,
            10**400,
        ]
        value = candidates[int(rng.integers(len(candidates)))]
        text = f"{section}: {{{name}: {_yaml_value(value)}}}\n"
        if name == "iterations" and section == "sgp" and value == 0:
            value = -1  # 0 is valid and cheap; keep the case hostile
            text = f"{section}: {{{name}: -1}}\n"
        path = work / "configs" / f"{key}.yaml"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        cases.append((f"{key} = {value!r}"[:60], path))
    structural = {
        "top level list": "- 1\n- 2\n",
        "section a list": "grid: [1, 2]\n",
        "unknown key": "grid: {width: 3}\n",
        "unknown section": "gird: {width_m: 3}\n",
        "robot name list": "robot: {name: [a]}\n",
        "robot name unknown": "robot: {name: spot}\n",
        "kernel unknown": "sgp: {kernel: rbf}\n",
        "mean unknown": "sgp: {mean: 3}\n",
        "statistic unknown": "baselines: {statistic: median}\n",
        "localization unknown": "trial: {localization: slam}\n",
        "integer keys": "1: 2\n",
        "broken yaml": "grid: {width_m: [\n",
        "yaml tabs": "grid:\n\twidth_m: 3\n",
        "100 km map": "grid: {width_m: 100000.0}\n",
        "min above max range": "preprocess: {min_range_m: 9.0, max_range_m: 2.0}\n",
        "z band inverted": "preprocess: {z_min_m: 2.0, z_max_m: -2.0}\n",
        "grid finer than 2000 cells": "grid: {resolution_m: 0.001}\n",
        "even plane window": "baselines: {plane_window_cells: 4}\n",
    }
    for name, text in structural.items():
        path = work / "configs" / f"s_{len(cases)}.yaml"
        path.write_text(text)
        cases.append((name, path))
    latin = work / "configs" / "latin.yaml"
    latin.write_bytes(b"robot: {name: h\xe9usky}\n")
    cases.append(("non-UTF-8 file", latin))
    toml = work / "configs" / "broken.toml"
    toml.write_text("[grid\nwidth_m = 3\n")
    cases.append(("broken toml", toml))
    cases.append(("missing file", work / "configs" / "nope.yaml"))
    cases.append(("a folder", work / "configs"))
    suffix = work / "configs" / "conf.ini"
    suffix.write_text("[grid]\n")
    cases.append(("unknown suffix", suffix))
    return cases


def argument_cases(sample: str, map_dir: str, out: str) -> list[tuple[list[str], bool]]:
    """Hostile arguments of every command (the bool: a plan, whose exit 1 means no path)."""
    plan = ["plan", map_dir, "--out", out]
    trial = ["trial", "--task", "T1", "--n", "1", "--out", out]
    cases: list[tuple[list[str], bool]] = []
    for goal in ["nan,0", "inf,1", "1", "1,2,3", "", "1e400,0", "a,b", "1e7,0", " , "]:
        cases.append(([*plan, "--goal", goal], True))
    for seed in ["-1", "x", str(2**40), "1.5"]:
        cases.append(([*plan, "--goal", "1,1", "--seed", seed], True))
    for it in ["-1", str(10**12), "x", "1e3"]:
        cases.append(([*plan, "--goal", "1,1", "--iterations", it], True))
    for frame in ["x", "1.5"]:
        cases.append(([*plan, "--goal", "1,1", "--frame", frame], True))
    cases.append((["plan", "--goal", "1,1", "--out", out, str(Path(out) / "missing")], True))
    cases.append((["plan", map_dir, "--out", out], True))  # no --goal
    for frames in ["a", "1:2:0", "1:2:-1", "1:2:3:4", "x:1", "1e3", "::0"]:
        cases.append((["map", sample, "--out", out, "--no-figures", "--frames", frames], False))
    cases.append((["map", sample, "--out", out, "--frames", "50:60"], False))
    cases.append((["map", sample, "--out", sample], False))  # out is a file
    cases.append((["map", sample, "--topic", "/nope", "--out", out], False))
    for n in ["0", "-1", "x", str(10**9)]:
        cases.append((["trial", "--task", "T1", "--n", n, "--out", out], False))
    for workers in ["0", "1000"]:
        cases.append(([*trial, "--workers", workers], False))
    for seed in ["-1", str(2**40)]:
        cases.append(([*trial, "--seed", seed], False))
    for apron in ["nan", "-1", "1e9", "inf"]:
        cases.append(([*trial, "--terrain", sample, "--apron", apron], False))
    for extra in [
        ["--start", "nan,0", "--goal", "1,1"],
        ["--start", "1,1"],
        ["--localization", "slam"],
        ["--method", "foo"],
        ["--method", ","],
        ["--env", "Z"],
        ["--terrain", str(Path(out) / "missing.npz"), "--start", "0,0", "--goal", "1,1"],
        ["--env", "A", "--terrain", sample],
    ]:
        cases.append(([*trial, *extra], False))
    cases.append((["trial", "--task", "T9", "--n", "1", "--out", out], False))
    cases.append((["trial", "--n", "1", "--out", out], False))  # no task, env or terrain
    for mf in ["-1", "x"]:
        cases.append((["info", sample, "--max-frames", mf], False))
    cases.append((["info"], False))
    cases.append((["info", sample, "--topic", "/x"], False))
    cases.append((["report", str(Path(out) / "missing"), "--out", out], False))
    cases.append((["report", map_dir, "--out", out, "--frame", "x"], False))
    cases.append((["report", map_dir, "--out", out, "--terrain", "nowhere.npz"], False))
    for res in ["nan", "-1", "0", "inf", "1e-9"]:
        cases.append((["mosaic", map_dir, "--out", out, "--resolution", res], False))
    cases.append((["mosaic", str(Path(out) / "missing"), "--out", out], False))
    cases.append((["mosaic", sample, "--out", out], False))  # a scan file, not a map folder
    cases.append((["export", str(Path(out) / "missing"), "--out", out], False))
    cases.append((["export", sample, "--out", out], False))
    cases.append((["export"], False))
    for frames in ["a", "1:2:0"]:
        cases.append(([*plan, "--goal", "1,1", "--frames", frames], True))
    cases.append((["frobnicate"], False))
    cases.append((["map", "--bogus"], False))
    return cases


def main() -> int:
    parser = common.parser(__doc__)
    parser.add_argument("--inputs", type=int, default=500)
    parser.add_argument("--seed", type=int, default=0)
    args, record = common.start(__file__, __doc__, parser)
    runner = CliRunner()
    work = Path(tempfile.mkdtemp(prefix="gpnav-fuzz-"))
    details: list[str] = []
    accepted: list[str] = []  # hostile cases that are valid after all (0 where 0 is allowed)
    try:
        with common.Stopwatch() as inputs_watch:
            inputs = fuzz_inputs(work, args.inputs, args.seed, runner, details)
        with common.Stopwatch() as hostile_watch:
            sample = str(work / "bases" / "base.npz")
            small = work / "small.yaml"
            map_dir = str(work / "map-sample")
            made = runner.invoke(app, ["map", sample, "--out", map_dir, "--config", str(small)])
            assert made.exit_code == 0, made.output
            rng = np.random.default_rng(args.seed)
            hostile: Counter[str] = Counter()
            out = str(work / "out")
            cases = [
                (
                    "config " + label,
                    ["map", sample, "--out", out, "--no-figures", "--force", "--config", str(path)],
                    False,
                )
                for label, path in config_cases(work, rng)
            ]
            n_config = len(cases)
            cases += [
                ("args " + " ".join(argv), argv, is_plan)
                for argv, is_plan in argument_cases(sample, map_dir, out)
            ]
            n_args = len(cases) - n_config
            for label, argv, is_plan in cases:
                result = runner.invoke(app, argv)
                got = classify(result, is_plan)
                hostile[got] += 1
                if got == OTHER:
                    details.append(f"{label}: {_describe(result)}")
                elif got == ACCEPTED:
                    accepted.append(f"{label} (exit {result.exit_code})")
    finally:
        shutil.rmtree(work, ignore_errors=True)
    kinds = (ACCEPTED, ONE_LINE, OTHER)
    record.table(
        f"outcomes (seed {args.seed})",
        ["corpus", "s", *kinds],
        [
            [
                f"{sum(inputs.values())} mutated inputs",
                round(inputs_watch.s),
                *(inputs[k] for k in kinds),
            ],
            [
                f"{n_args + n_config} hostile cases ({n_args} argument lists, "
                f"{n_config} configuration files)",
                round(hostile_watch.s),
                *(hostile[k] for k in kinds),
            ],
        ],
    )
    for line in accepted:
        record.note(f"accepted: {line}")
    for line in details:
        record.note(f"! {line}")
    record.write()
    return 1 if inputs[OTHER] or hostile[OTHER] else 0


if __name__ == "__main__":
    sys.exit(main())
