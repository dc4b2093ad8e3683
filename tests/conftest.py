"""Shared test fixtures."""

from __future__ import annotations

from pathlib import Path

import pytest

SHARED = Path(__file__).resolve().parents[2] / "shared"
ENV_A_DIR = SHARED / "data" / "env_a"


@pytest.fixture
def env_a_dir() -> Path:
    """The real Environment A model folder; tests skip where ../shared is absent."""
    if not (ENV_A_DIR / "meshes" / "env_a.dae").is_file():
        pytest.skip("../shared/data/env_a is not present")
    return ENV_A_DIR
