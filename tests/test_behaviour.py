"""What gpnav writes is unchanged: maps, plans and trial rows against the recorded digests.

A change that means to leave behaviour alone (a move, a split, a rename) keeps every digest of
``tests/fixtures/behaviour_digests.json``; a change that means to alter behaviour records them
anew with ``python tests/behaviour_digests.py --record`` and says why in its commit. The digests
are bit-exact, so on an install other than the recorded one the test is skipped."""

from __future__ import annotations

import json

import pytest

from tests.behaviour_digests import RECORD, compute, install


def _differences(recorded: object, now: object, where: str = "") -> list[str]:
    if isinstance(recorded, dict) and isinstance(now, dict):
        out = []
        for key in sorted(set(recorded) | set(now)):
            out += _differences(recorded.get(key), now.get(key), f"{where}/{key}")
        return out
    return [] if recorded == now else [f"{where}: {recorded} -> {now}"]


def test_maps_plans_and_trials_match_the_recorded_digests() -> None:
    record = json.loads(RECORD.read_text())
    if record["install"] != install():
        pytest.skip(f"digests recorded on another install: {record['install']}")
    assert _differences(record["digests"], compute()) == []
