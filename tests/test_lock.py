"""The lock follows pyproject.toml: every requirement of the README's install is pinned in it
(torch aside, whose source the environment chooses), and README, pyproject and the lock's header
name the same refresh command."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LOCK = ROOT / "requirements-py311.lock"


def _name(requirement: str) -> str:
    return re.split(r"[<>=!~;\[ ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _pins() -> dict[str, str]:
    found = re.findall(r"^([A-Za-z0-9_.\-]+)==(\S+)", LOCK.read_text(), flags=re.M)
    return {name.lower().replace("_", "-"): version for name, version in found}


def test_every_requirement_of_the_install_is_pinned() -> None:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    wanted = [*project["dependencies"], *project["optional-dependencies"]["dev"]]
    wanted += project["optional-dependencies"]["ray"]
    missing = {_name(r) for r in wanted} - set(_pins()) - {"torch"}
    assert not missing, f"refresh the lock (README: Refresh the lock): {sorted(missing)} missing"
    assert "torch" not in _pins()  # the environment's build: pinned in pyproject alone


def test_readme_pyproject_and_the_lock_name_one_refresh_command() -> None:
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    command = pyproject["tool"]["uv"]["pip"]["custom-compile-command"]
    assert f"#    {command}\n" in LOCK.read_text()
    assert f"Refresh the lock: `{command}`" in (ROOT / "README.md").read_text()
