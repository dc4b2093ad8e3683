"""docs/configuration.md, written from the sections' fields: their defaults, ranges or choices
and meanings (the string beneath each field), so the reference cannot drift from the code.

``python -m gpnav.config > docs/configuration.md`` regenerates it; tests/test_config.py fails
when the committed file differs from ``reference_markdown()``.
"""

from __future__ import annotations

import ast
import dataclasses
import inspect
import typing
from typing import Any, Literal

from gpnav.config import sections
from gpnav.config.load import ACROSS_KEYS, ORDERED, ROBOT_PROFILES
from gpnav.config.sections import RobotProfile, section_types

COMMAND = "python -m gpnav.config > docs/configuration.md"

_INTRO = f"""# Configuration reference

Generated from the dataclasses in `gpnav/config/sections.py` by `{COMMAND}`;
do not edit it by hand (tests/test_config.py fails when it is stale).

A configuration file (`--config FILE`, YAML or TOML) holds one table per section below, e.g.
`grid: {{resolution_m: 0.1}}`; it overlays the defaults, and flags overlay the file. A key not
listed here is rejected. Every value is checked when the configuration loads: each number against
its range (NaN and infinities are refused), each choice against its list; the message names the
key, the value and the limit, e.g. `config.grid.resolution_m: must be > 0 and <= 100, got 0`.
"""


def _value(value: Any) -> str:
    """A default as YAML reads it back (PyYAML wants a dot in a float's mantissa)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        text = repr(value)
        if "e" in text and "." not in text:
            mantissa, exponent = text.split("e")
            text = f"{mantissa}.0e{exponent}"
        return text
    return str(value)


def field_docs() -> dict[str, dict[str, str]]:
    """Class name -> field name -> the string beneath the field (its meaning), one paragraph."""
    tree = ast.parse(inspect.getsource(sections))
    docs: dict[str, dict[str, str]] = {}
    for node in tree.body:
        if not isinstance(node, ast.ClassDef):
            continue
        docs[node.name] = {}
        for item, after in zip(node.body, node.body[1:], strict=False):
            doc = getattr(after, "value", None)
            if isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
                if isinstance(after, ast.Expr) and isinstance(doc, ast.Constant):
                    docs[node.name][item.target.id] = " ".join(str(doc.value).split())
    return docs


def _allowed(f: dataclasses.Field, tp: Any) -> str:
    if typing.get_origin(tp) is Literal:
        return "one of " + ", ".join(typing.get_args(tp))
    if tp is bool:
        return "true or false"
    limit = f.metadata["limit"].describe()
    return f"integer {limit}" if tp is int else limit


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def _section(key: str, cls: type, docs: dict[str, str]) -> list[str]:
    hints = typing.get_type_hints(cls)
    lines = [
        f"## `{key}`",
        "",
        _cell(cls.__doc__ or ""),
        "",
        "| key | default | range or choices | meaning |",
        "| --- | --- | --- | --- |",
    ]
    for f in dataclasses.fields(cls):
        allowed = _allowed(f, hints[f.name])
        row = [f"`{f.name}`", f"`{_value(f.default)}`", allowed, docs.get(f.name, "")]
        lines.append("| " + " | ".join(_cell(c) for c in row) + " |")
    return [*lines, ""]


def _checks() -> list[str]:
    lines = ["## Checks across keys", ""]
    lines += [f"- `{low}` below `{high}`" for low, high in ORDERED]
    lines += [f"- {check}" for check in ACROSS_KEYS]
    return [*lines, ""]


def _profiles() -> list[str]:
    names = list(ROBOT_PROFILES)
    keys = [k for k in (f.name for f in dataclasses.fields(RobotProfile)) if k != "name"]
    changed = [k for k in keys if any(k in ROBOT_PROFILES[n] for n in names)]
    defaults = RobotProfile()
    lines = [
        "## Robot profiles",
        "",
        "`robot: {name: NAME}` in a file or a flag starts the `robot` section from that profile;",
        "the keys given beside it then overlay the profile. The profiles differ in these keys:",
        "",
        "| key | " + " | ".join(names) + " |",
        "| --- |" + " --- |" * len(names),
    ]
    for k in changed:
        values = [ROBOT_PROFILES[n].get(k, getattr(defaults, k)) for n in names]
        lines.append(f"| `{k}` | " + " | ".join(f"`{_value(v)}`" for v in values) + " |")
    return [*lines, ""]


def reference_markdown() -> str:
    """The text of docs/configuration.md."""
    docs = field_docs()
    lines = [_INTRO]
    for key, cls in section_types():
        lines += _section(key, cls, docs.get(cls.__name__, {}))
    lines += _checks() + _profiles()
    return "\n".join(lines).rstrip("\n") + "\n"
