"""The packages' order holds: a module imports only from its own layer or from earlier ones, and
no modules import each other in a circle. The library's core stays free of I/O, simulation and
plotting libraries, and the CLI's entry point imports none of the heavy ones, so `gpnav --help`
stays instant.

The order is read from every module's imports at any depth (inside functions and
``TYPE_CHECKING`` blocks too), parsed with ``ast``. Imports alone prove little about what runs
(a function can import a heavy module when called), so the core's calls are run too, in a fresh
interpreter, and what they loaded is checked afterwards."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# Earliest first; a module may import from its own layer and the layers before it.
LAYERS = (
    (
        "gpnav",
        "gpnav.errors",
        "gpnav.grid",
        "gpnav.atomic",
        "gpnav.npzfile",
        "gpnav.config",
        "gpnav.protocols",
    ),
    ("gpnav.ingest",),
    ("gpnav.traversability",),
    ("gpnav.mapping",),
    ("gpnav.planning",),
    ("gpnav.control",),
    ("gpnav.simulation",),
    ("gpnav.evaluation",),
    ("gpnav.export",),
    ("gpnav.figures",),
    ("gpnav.runs",),
    ("gpnav.reporting",),
    ("gpnav_cli",),
)

HEAVY = ("torch", "gpytorch", "rosbags", "open3d", "pybullet", "matplotlib", "scipy")
NOT_IN_CORE = ("rosbags", "pybullet", "matplotlib")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


MODULES = {
    _module_name(p): p
    for package in ("gpnav", "gpnav_cli")
    for p in sorted((ROOT / package).rglob("*.py"))
}


def _layer(module: str) -> int:
    """The index in ``LAYERS`` of the longest prefix of ``module`` (``gpnav`` itself: the base)."""
    best, best_len = None, -1
    for index, names in enumerate(LAYERS):
        for name in names:
            matches = module == name or (name != "gpnav" and module.startswith(name + "."))
            if matches and len(name) > best_len:
                best, best_len = index, len(name)
    if best is None:
        raise AssertionError(f"{module} belongs to no layer of LAYERS: add it there")
    return best


def _imports(module: str) -> set[str]:
    """The gpnav modules ``module`` imports, at any depth (``from a import b``: ``a.b`` when that
    is a module, else ``a``)."""
    path = MODULES[module]
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join([*anchor, base] if base else anchor)
            names = [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            while name and name not in MODULES:  # a name from a module: the module
                name = name.rpartition(".")[0]
            if name and name != module:
                found.add(name)
    return found


GRAPH = {module: _imports(module) for module in MODULES}


def test_every_module_belongs_to_a_layer() -> None:
    for module in MODULES:
        _layer(module)


def test_no_module_imports_a_later_layer() -> None:
    against = [
        f"{module} (layer {_layer(module)}) imports {target} (layer {_layer(target)})"
        for module, targets in GRAPH.items()
        for target in sorted(targets)
        if _layer(target) > _layer(module)
    ]
    assert against == []


def _circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_no_modules_import_each_other_in_a_circle() -> None:
    assert _circles(GRAPH) == []


def test_the_circle_finder_finds_circles() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert _circles(graph) == [["a", "b", "c"]]


def _loaded(code: str, watch: tuple[str, ...]) -> list[str]:
    """The modules of ``watch`` that are loaded after running ``code`` in a fresh interpreter."""
    code += f"\nimport sys; print(','.join(m for m in {watch!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return [m for m in out.stdout.splitlines()[-1].split(",") if m]


@pytest.mark.parametrize(
    "module",
    [
        "gpnav.mapping.pipeline",
        "gpnav.mapping.sgp",
        "gpnav.mapping.binned",
        "gpnav.mapping.global_map",
        "gpnav.mapping.mosaic",
        "gpnav.traversability.features",
        "gpnav.planning.rrt_star",
        "gpnav.planning.gridsearch",
        "gpnav.planning.global_plan",
        "gpnav.planning.document",
        "gpnav.control.diff_drive",
    ],
)
def test_core_imports_no_io_simulation_or_plotting(module: str) -> None:
    assert _loaded(f"import {module}", ("rosbags", "open3d", *NOT_IN_CORE)) == []


@pytest.mark.parametrize(
    ("module", "foreign"),
    [
        ("gpnav.mapping.binned", "gpnav.ingest.preprocess"),  # a map, not a reader
        ("gpnav.mapping.global_map", "gpnav.planning"),  # a map, not a planner
        ("gpnav.evaluation.baselines", "gpnav.evaluation.methods"),  # the table imports them
    ],
)
def test_modules_do_not_reach_across_layers(module: str, foreign: str) -> None:
    loaded = f"[m for m in sys.modules if m.startswith({foreign!r})]"
    code = f"import sys\nimport {module}\nprint(','.join({loaded}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


CALLS = """
import numpy as np
from gpnav.config import GpnavConfig
from gpnav.ingest.scan import Scan
from gpnav.mapping.pipeline import map_scan
from gpnav.planning.document import plan_document
from gpnav.planning.rrt_star import plan_path
from gpnav.runs.map_run import map_input
from gpnav.runs.plans import write_plan

cfg = GpnavConfig()
cfg.planner.iterations = 200
xy = np.random.default_rng(0).uniform(-5.0, 5.0, (1500, 2))
points = np.column_stack([xy, 0.1 * np.sin(xy[:, 0]) - 0.6])
local_map = map_scan(Scan(points=points, stamp_ns=0, roll=0.0, pitch=0.0), cfg)
plan = plan_path(local_map, (3.0, 1.0), cfg.planner, cfg.robot)
assert plan.ok
local_map.save({out!r} + "/frame.npz")
doc = plan_document(plan, local_map, (3.0, 1.0), frame="map")
write_plan({out!r} + "/plan.json", doc, local_map, plan)
np.savez({out!r} + "/scan.npz", points=points)
map_input({out!r} + "/scan.npz", {out!r} + "/map", cfg, figures=False)
"""


def test_map_scan_and_plan_path_load_no_io_simulation_or_plotting(tmp_path: Path) -> None:
    """What the closed-loop trial calls every step, and the writers of frames and plans without
    figures (a scan file that is not a bag in, JSON and NPZ out), load none of them."""
    assert _loaded(CALLS.format(out=str(tmp_path)), NOT_IN_CORE) == []


def test_cli_entry_point_imports_no_heavy_library() -> None:
    assert _loaded("import gpnav_cli.main", HEAVY) == []
