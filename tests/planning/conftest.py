"""Planner test fixtures."""

from __future__ import annotations

import pytest

from gpnav.config import PlannerConfig, RobotProfile


@pytest.fixture
def planner() -> PlannerConfig:
    return PlannerConfig()


@pytest.fixture
def robot() -> RobotProfile:
    return RobotProfile()
