"""Build the figure-style report of a set of run folders (``gpnav report``).

``build_report`` reads every run (trial, map and plan folders), draws Table I and the method
comparison, the Fig. 2-5 style figures and the stage-time distributions, and writes into
``out_dir``: ``report.html`` (self-contained, PNGs embedded as base64), ``report.md``,
``report.json`` (inputs, gpnav version, files, what was skipped), ``figures/NAME.png|pdf`` and
``tables/NAME.csv|md|tex``. A figure whose data a folder lacks is skipped and the report says so.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gpnav import __version__
from gpnav.atomic import write_json, write_text
from gpnav.config import RobotProfile
from gpnav.errors import InputError
from gpnav.reporting import figures as F
from gpnav.reporting.builder import ReportBuilder, Section
from gpnav.reporting.differences import differences, findings
from gpnav.reporting.runs import (
    RunSet,
    TrialRun,
    as_bool,
    discover_runs,
    load_runs,
)
from gpnav.reporting.tables import Table, method_comparison, table_one
from gpnav.simulation.terrain import Terrain

# the paper's order, with the per-frame plans after the map frame
SECTION_ORDER = ("Tables", "Fig. 2", "Fig. 3", "Plans along", "Fig. 4", "Fig. 5", "Time")


@dataclass
class ReportResult:
    """What ``build_report`` wrote."""

    out_dir: Path
    html: Path
    markdown: Path
    figures: list[Path]
    tables: list[Path]
    skipped: list[str]
    runs: list[Path]


def resolve_terrain(
    spec: str | Path | None, options: dict[str, float] | None = None
) -> Terrain | None:
    """A terrain from an environment name (A, B), ``sample`` (the sample data's terrain) or a
    terrain file (DEM, LiDAR cloud or mesh, via the loaders, with the ``resolution_m`` and
    ``height_scale`` of ``options`` a trial recorded); None for None."""
    if spec is None:
        return None
    text = str(spec)
    if text.lower() == "sample":
        from gpnav.simulation.sample import sample_terrain

        return sample_terrain()
    if text.upper() in ("A", "B"):
        from gpnav.simulation.environments import environment

        return environment(text)
    from gpnav.simulation.loaders import load_terrain

    options = options or {}
    return load_terrain(
        Path(text), options.get("resolution_m"), height_scale=options.get("height_scale")
    )


def _trial_terrain(run: TrialRun, cache: dict[str, Terrain | None]) -> Terrain | None:
    """The terrain a trial ran on: its summary's terrain file, else its environment."""
    spec = run.summary.get("terrain") or run.summary.get("env")
    if not spec:
        return None
    apron = float(run.summary.get("terrain_apron_m") or 0.0)
    options = run.summary.get("terrain_options") or {}
    key = f"{spec}|{apron}|{sorted(options.items())}"
    if key not in cache:
        try:
            terrain = resolve_terrain(str(spec), options)
            cache[key] = terrain.with_apron(apron) if terrain is not None else None
        except InputError:
            cache[key] = None
    return cache[key]


def _xy(value: Any) -> tuple[float, float] | None:
    if isinstance(value, list | tuple) and len(value) >= 2:
        return float(value[0]), float(value[1])
    return None


def _label(run: TrialRun, row: dict[str, Any], with_loc: bool) -> str:
    return run.method_of(row) + (f" / {run.localization_of(row)}" if with_loc else "")


def _series(runs: list[TrialRun], section: Section, what: str) -> list[F.TrialSeries]:
    """Every recorded trajectory of ``runs``; trials without one are noted in ``section``."""
    with_loc = len({r.localization_of(row) for r in runs for row in r.rows}) > 1
    out: list[F.TrialSeries] = []
    missing: list[str] = []
    for run in runs:
        for row in run.rows:
            trial = int(row["trial"])
            arrays = run.trajectory(trial)
            if arrays is None:
                missing.append(f"{run.path.name}#{trial}")
                continue
            out.append(
                F.TrialSeries(
                    _label(run, row, with_loc),
                    trial,
                    as_bool(row.get("success", False)),
                    str(row.get("end_reason", "")),
                    arrays,
                )
            )
    if missing:
        shown = ", ".join(missing[:6]) + (" ..." if len(missing) > 6 else "")
        section.notes.append(f"{what}: no trajectory file for {len(missing)} trial(s): {shown}")
    return out


def _has(series: list[F.TrialSeries], keys: tuple[str, ...]) -> list[F.TrialSeries]:
    return [s for s in series if all(k in s.arrays for k in keys)]


def _robot(run: TrialRun) -> RobotProfile:
    """The robot profile recorded in a trial's configuration (defaults where absent)."""
    robot = (run.summary.get("config") or {}).get("robot") or {}
    defaults = RobotProfile()
    return RobotProfile(
        **{k: robot.get(k, getattr(defaults, k)) for k in defaults.__dataclass_fields__}
    )


def safest_trial(series: list[F.TrialSeries]) -> F.TrialSeries | None:
    """The safest trial: the lowest max|roll| + max|pitch| over the successful trials (over all
    trials when none succeeded)."""
    pool = [s for s in series if s.success] or series
    if not pool:
        return None
    score = [float(np.max(np.abs(s.get("roll"))) + np.max(np.abs(s.get("pitch")))) for s in pool]
    return pool[int(np.argmin(score))]


def _by_task(runs: list[TrialRun]) -> dict[tuple[str, str], list[TrialRun]]:
    out: dict[tuple[str, str], list[TrialRun]] = defaultdict(list)
    for run in runs:
        out[(run.env, run.task)].append(run)
    return dict(sorted(out.items()))


def _trial_sections(b: ReportBuilder, runs: list[TrialRun], terrain_override: Terrain | None):
    tables = b.section("Tables")
    if not runs:
        tables.notes.append("Table I and the method comparison: no trial run given")
    else:
        b.add_table(tables, table_one(runs))
        comparison = method_comparison(runs)
        if comparison is None:
            tables.notes.append("method comparison: every task has a single method")
        else:
            b.add_table(tables, comparison)
        tested = differences(runs)
        if tested is None:
            tables.notes.append("differences: no task has several methods at one localisation")
        else:
            b.add_table(tables, tested)
            tables.findings += findings(tested)

    fig2 = b.section("Fig. 2 style: environments with every trial's path")
    envs: dict[str, list[TrialRun]] = defaultdict(list)
    for run in runs:
        envs[run.env].append(run)
    cache: dict[str, Terrain | None] = {}
    for env, env_runs in sorted(envs.items()):
        series = _has(_series(env_runs, fig2, f"env {env}"), ("x", "y"))
        if not series:
            fig2.notes.append(f"env {env}: no trajectory with x and y")
            continue
        terrain = _trial_terrain(env_runs[0], cache) or terrain_override
        if terrain is None:
            fig2.notes.append(f"env {env}: terrain unknown, paths drawn without contours")
        tasks = []
        for (_, task), task_runs in _by_task(env_runs).items():
            start, goal = (
                _xy(task_runs[0].summary.get("start")),
                _xy(task_runs[0].summary.get("goal")),
            )
            if start is not None and goal is not None:
                tasks.append((task, start, goal))
        fig = b.new_figure(7.0, 6.0)
        names = ", ".join(t for t, _, _ in tasks) or "?"
        F.draw_environment_paths(
            fig.add_subplot(), terrain, series, tasks, f"Environment {env}: {names}"
        )
        b.add_figure(
            fig2,
            fig,
            f"fig2_env_{env}",
            f"Environment {env}",
            f"Topographic map of environment {env} with the path of every trial "
            f"({len(series)}); solid: successful, dashed red: failed (x marks where it ended).",
        )

    fig4 = b.section("Fig. 4 style: velocity over time")
    fig5 = b.section("Fig. 5 style: roll and pitch over time")
    for (env, task), task_runs in _by_task(runs).items():
        tag = f"{env}_{task}"
        series = _series(task_runs, fig4, f"{env}/{task}")
        vel = _has(series, ("t", "v", "roll", "pitch"))
        if vel:
            fig = b.new_figure(10.0, 3.6)
            ax_all, ax_safe = fig.subplots(1, 2, sharey=True)
            F.draw_velocity_band(ax_all, vel, f"{env}/{task}: every trial ({len(vel)})")
            best = safest_trial(vel)
            which = "safest trial" if best.success else "least tilted trial (none succeeded)"
            F.draw_velocity(ax_safe, [best], f"{env}/{task}: {which} #{best.trial}, {best.label}")
            b.add_figure(
                fig4,
                fig,
                f"fig4_velocity_{tag}",
                f"Velocity, {env}/{task}",
                "Left: linear velocity of every trial (thin grey; failed: dashed red) under "
                "each method's median speed in each second, over the samples of its successful "
                "trials, and their interquartile band (the controller's sawtooth swing), where "
                "two or more trials ran. Right: the safest trial, the successful one with the "
                "lowest max|roll| + max|pitch|.",
            )
        else:
            fig4.notes.append(f"{env}/{task}: no trajectory with t, v, roll and pitch")
        att = _has(series, ("t", "roll", "pitch"))
        if att:
            robot = _robot(task_runs[0])
            fig = b.new_figure(10.0, 3.6)
            ax_r, ax_p = fig.subplots(1, 2)
            F.draw_attitude(ax_r, att, "roll", robot.roll_limit_rad, f"{env}/{task}: roll")
            F.draw_attitude(ax_p, att, "pitch", robot.pitch_limit_rad, f"{env}/{task}: pitch")
            b.add_figure(
                fig5,
                fig,
                f"fig5_attitude_{tag}",
                f"Roll and pitch, {env}/{task}",
                f"Roll and pitch of every trial ({len(att)}); dashed: the {robot.name}'s limits "
                f"(roll {robot.roll_limit_rad} rad, pitch {robot.pitch_limit_rad} rad).",
            )
        else:
            fig5.notes.append(f"{env}/{task}: no trajectory with t, roll and pitch")
    if not runs:
        for s in (fig2, fig4, fig5):
            s.notes.append("no trial run given")


def _stage_section(b: ReportBuilder, runs: RunSet) -> None:
    from gpnav.reporting.timings import stage_times

    sec = b.section("Time of each pipeline stage")
    times = stage_times(runs)
    sec.notes += times.notes
    panels = [(d, unit) for d, unit in ((times.per_call_ms, "ms"), (times.per_trial_s, "s")) if d]
    if not panels:
        sec.notes.append("no stage timings in any run")
        return
    rows = max(len(d) for d, _ in panels)
    fig = b.new_figure(6.0 * len(panels) + 1.0, 0.55 * rows + 1.8)
    axes = np.atleast_1d(fig.subplots(1, len(panels)))
    titles = {"ms": "per call", "s": "per trial (total)"}
    for ax, (samples, unit) in zip(axes, panels, strict=True):
        F.draw_stage_times(ax, samples, unit, f"Stage time {titles[unit]}")
    b.add_figure(
        sec,
        fig,
        "stage_times",
        "Stage times",
        "Distribution of the time each stage takes (box: quartiles, red: median, whiskers: 1.5 "
        "IQR, log scale). Per call: every frame of a map run; for trials, each trial's median "
        "call. Per trial: each trial's total time in a stage.",
    )


def _truth_section(b: ReportBuilder, runs: RunSet) -> None:
    """Per-frame elevation RMSE and 2-sigma coverage of map runs scored by ``--terrain``."""
    sec = b.section("Map accuracy against the true surface")
    records: list[dict[str, Any]] = []
    for run in runs.maps:
        truth = run.summary.get("truth")
        if not isinstance(truth, dict) or not isinstance(truth.get("frames"), dict):
            sec.notes.append(f"{run.path.name}: not scored (map it with --terrain)")
            continue
        for frame, s in sorted(truth["frames"].items(), key=lambda kv: int(kv[0])):
            records.append({"run": run.path.name, "frame": int(frame), **s})
    if not records:
        if not runs.maps:
            sec.notes.append("no map run given")
        return

    def num(v: Any, decimals: int) -> str:
        return "n/a" if v is None else f"{float(v):.{decimals}f}"

    columns = ["run", "frame", "RMSE m (confident)", "RMSE m (all)", "2-sigma coverage"]
    cells = [
        [
            r["run"],
            str(r["frame"]),
            num(r.get("rmse_m"), 3),
            num(r.get("rmse_all_m"), 3),
            num(r.get("coverage_2sigma"), 2),
        ]
        for r in records
    ]
    b.add_table(
        sec,
        Table(
            "map_accuracy",
            "Elevation error of every scored map frame",
            "RMSE of the GP mean against the true surface over the cells the map is confident "
            "about (sigma <= sigma_crit) and over all cells on the terrain; coverage: share of "
            "cells whose true height lies within mu +- 2 sigma (0.95 for a calibrated GP).",
            columns,
            cells,
            [[False] * len(columns) for _ in cells],
            records,
        ),
    )


def build_report(
    run_dirs: Sequence[str | Path] | None = None,
    out_dir: str | Path = "reports/report",
    frame: int | None = None,
    terrain: str | Path | None = None,
    reports_root: str | Path = "reports",
    progress: Callable[[str], None] | None = None,
) -> ReportResult:
    """Write the report of ``run_dirs`` (default: every run folder under ``reports_root``) into
    ``out_dir``. ``frame`` picks the map frame of the Fig. 3 style figure (default: the last);
    ``terrain`` (A, B, sample or a terrain file) is the ground truth under the map frames, and
    of trials whose summary names no environment or terrain.

    A folder that is no gpnav run raises ``InputError``; so does an empty selection."""
    from gpnav.reporting.sweep_figure import split_sweeps, sweep_section

    out = Path(out_dir)
    if run_dirs:
        paths = [Path(p) for p in run_dirs]
    else:
        paths = [p for p in discover_runs(reports_root) if p.resolve() != out.resolve()]
        if not paths:
            raise InputError(
                "no gpnav run folders found (run gpnav map, plan or trial)", reports_root
            )
    sweeps, paths = split_sweeps(paths)  # a gpnav sweep folder: its figure (the end)
    runs = load_runs(paths)
    terrain_override = resolve_terrain(terrain)
    b = ReportBuilder(out)
    step = progress or (lambda _msg: None)
    step("tables and trial figures")
    _trial_sections(b, runs.trials, terrain_override)
    step("map frame figure")
    from gpnav.reporting.frame_figure import frame_section

    frame_section(b, runs, frame, terrain_override)
    step("per-frame plans")
    from gpnav.reporting.flipbook import flipbook_section

    flipbook_section(b, runs)
    step("map accuracy")
    _truth_section(b, runs)
    step("stage times")
    _stage_section(b, runs)
    if sweeps:
        step("sweeps")
        sweep_section(b, sweeps)
    step("HTML and Markdown")
    b.sections.sort(
        key=lambda sec: next(
            (i for i, prefix in enumerate(SECTION_ORDER) if sec.title.startswith(prefix)),
            len(SECTION_ORDER),
        )
    )
    from gpnav.reporting.html import render_html, render_markdown

    html_path, md_path = out / "report.html", out / "report.md"
    paths = sweeps + paths
    write_text(html_path, render_html(b.sections, runs, paths))
    write_text(md_path, render_markdown(b.sections, runs, paths))
    write_json(
        out / "report.json",
        {
            "gpnav_version": __version__,
            "runs": [str(p) for p in paths],
            "frame": frame,
            "terrain": None if terrain is None else str(terrain),
            "figures": [str(p.relative_to(out)) for p in b.figure_paths],
            "tables": [str(p.relative_to(out)) for p in b.table_paths],
            "skipped": b.skipped,
        },
    )
    return ReportResult(out, html_path, md_path, b.figure_paths, b.table_paths, b.skipped, paths)
