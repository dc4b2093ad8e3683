"""Every configuration value is checked when the configuration loads, with the limit named."""

from __future__ import annotations

import dataclasses
import typing
from pathlib import Path

import pytest

from gpnav.config import LIMITS, GpnavConfig, load_config, merge, validate
from gpnav.config.reference import COMMAND, field_docs, reference_markdown
from gpnav.errors import ConfigError

REFERENCE = Path(__file__).resolve().parents[1] / "docs" / "configuration.md"


def _numeric_keys() -> list[str]:
    keys = []
    for section in dataclasses.fields(GpnavConfig):
        cls = section.default_factory  # type: ignore[misc]
        for name, tp in typing.get_type_hints(cls).items():
            if tp in (int, float):
                keys.append(f"{section.name}.{name}")
    return keys


def test_every_numeric_setting_has_a_limit_and_the_defaults_hold_them():
    assert sorted(_numeric_keys()) == sorted(LIMITS)
    validate(GpnavConfig())
    load_config(overrides={"robot": {"name": "jackal"}})
    from gpnav.simulation.environments import ENV_PRESETS

    for preset in ENV_PRESETS.values():
        validate(merge(GpnavConfig(), preset))


@pytest.mark.parametrize(
    "overrides,needle",
    [
        ({"trial": {"physics_hz": 0}}, "trial.physics_hz: must be >= 1 and <= 10000, got 0"),
        ({"controller": {"rate_hz": 0}}, "controller.rate_hz: must be > 0"),
        ({"grid": {"resolution_m": 0}}, "grid.resolution_m: must be > 0"),
        ({"grid": {"resolution_m": -0.2}}, "grid.resolution_m: must be > 0"),
        ({"grid": {"resolution_m": float("nan")}}, "got nan"),
        ({"sgp": {"inducing_points": 0}}, "sgp.inducing_points: must be >= 4"),
        ({"sgp": {"inducing_points": -5}}, "sgp.inducing_points: must be >= 4"),
        ({"sgp": {"point_sigma_m": float("nan")}}, "sgp.point_sigma_m: must be > 0"),
        ({"lidar": {"beams": 0}}, "lidar.beams: must be >= 1"),
        ({"preprocess": {"memory_scans": -1}}, "preprocess.memory_scans: must be >= 0"),
        ({"grid": {"width_m": 0}}, "grid.width_m: must be > 0"),
        ({"grid": {"width_m": 100_000.0}}, "grid.width_m: must be > 0 and <= 10000"),
        ({"grid": {"width_m": 5000.0}}, "2 to 2000 cells a side"),
        ({"grid": {"width_m": 0.1}}, "2 to 2000 cells a side"),
        ({"planner": {"iterations": 10**7}}, "planner.iterations: must be >= 0 and <= 1000000"),
        ({"planner": {"seed": -1}}, "planner.seed: must be >= 0"),
        ({"preprocess": {"min_range_m": 6.0}}, "min_range_m (6) must be below"),
        ({"lidar": {"beams": 1024, "azimuth_samples": 100_000}}, "at most 10,000,000 rays"),
        ({"trial": {"timeout_s": float("inf")}}, "trial.timeout_s"),
        ({"sgp": {"iterations": 10**400}}, "sgp.iterations: must be"),
        ({"sgp": {"contact_sigma_m": 10**400}}, "number out of range"),
    ],
)
def test_a_value_out_of_range_names_the_key_and_the_limit(overrides, needle):
    with pytest.raises(ConfigError, match="config.") as info:
        load_config(overrides=overrides)
    assert needle in str(info.value)
    assert "\n" not in str(info.value)


@pytest.mark.parametrize(
    "overrides,needle",
    [
        ({"sgp": {"kernel": "rbf"}}, "sgp.kernel: must be one of se, matern32, matern52, rq"),
        ({"sgp": {"mean": "zero"}}, "sgp.mean: must be one of linear, constant"),
        ({"baselines": {"statistic": "median"}}, "baselines.statistic: must be one of mean, max"),
        ({"trial": {"localization": "aloam"}}, "trial.localization: must be one of gt, noisy"),
        ({"robot": {"name": ["a"]}}, "robot.name: must be one of husky, jackal, got ['a']"),
        ({"robot": {"name": "spot"}}, "robot.name: must be one of husky, jackal"),
        ({"sgp": {"kernel": 3}}, "sgp.kernel: must be one of"),
    ],
)
def test_choices_are_checked_when_the_configuration_loads(overrides, needle):
    with pytest.raises(ConfigError) as info:
        load_config(overrides=overrides)
    assert needle in str(info.value)


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("latin.yaml", b"robot: {name: h\xe9usky}\n", "not UTF-8"),
        ("nested.yaml", b"robot: {name: [a]}\n", "robot.name: must be one of"),
        ("keys.yaml", b"1: 2\ngrid: {3: 4}\n", "unknown key 1"),
        ("broken.toml", b"[grid\nwidth_m = ", "cannot parse"),
    ],
)
def test_bad_configuration_files(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ConfigError, match=message):
        load_config(path)


def test_good_configuration_file(tmp_path):
    good = tmp_path / "good.yaml"
    good.write_text("grid: {width_m: 6.0}\nsgp: {kernel: matern52}\n")
    cfg = load_config(good)
    assert (cfg.grid.width_m, cfg.sgp.kernel) == (6.0, "matern52")


def test_every_setting_says_what_it_means():
    docs = field_docs()
    for section in dataclasses.fields(GpnavConfig):
        cls = section.default_factory  # type: ignore[misc]
        missing = [f.name for f in dataclasses.fields(cls) if not docs[cls.__name__].get(f.name)]
        assert not missing, f"{cls.__name__}: no string beneath {missing}"


def test_the_configuration_reference_is_current():
    assert REFERENCE.read_text(encoding="utf-8") == reference_markdown(), (
        f"docs/configuration.md is stale: run `{COMMAND}` in the repository root"
    )
