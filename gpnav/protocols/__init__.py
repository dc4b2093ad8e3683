"""Sweep files shipped with gpnav, which ``gpnav sweep NAME`` runs by name: ``table1`` is the
paper's Table I (tasks, methods, localisation, trial counts, seeds)."""

from __future__ import annotations

from pathlib import Path

FOLDER = Path(__file__).resolve().parent


def protocol_names() -> list[str]:
    """The shipped protocols' names, sorted."""
    return sorted(p.stem for p in FOLDER.glob("*.yaml"))


def protocol_path(name: str) -> Path | None:
    """The shipped protocol called ``name`` (``table1`` or ``table1.yaml``), None for none."""
    path = FOLDER / (name if name.endswith(".yaml") else f"{name}.yaml")
    return path if "/" not in name and path.is_file() else None
