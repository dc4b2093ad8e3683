"""The sweep figure of ``gpnav report DIR`` on a ``gpnav sweep`` folder: success rate and path
length over the oracle's against each swept parameter, one line per task and method."""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from gpnav.reporting import figures as F
from gpnav.runs.folder import RunFolder
from gpnav.runs.tables import read_sweep_csv

if TYPE_CHECKING:
    from gpnav.reporting.builder import ReportBuilder


def is_sweep_folder(path: Path) -> bool:
    return RunFolder(path).is_sweep


def split_sweeps(paths: list[Path]) -> tuple[list[Path], list[Path]]:
    """(sweep folders, the other run folders) of ``paths``; a sweep's combinations without grid
    values (``table_folders``) join the others, as rows of Table I."""
    from gpnav.runs.sweep import table_folders

    sweeps = [p for p in paths if is_sweep_folder(p)]
    others = [p for p in paths if not is_sweep_folder(p)]
    inside = [f for s in sweeps for f in table_folders(s)]
    return sweeps, others + [f for f in inside if f not in others]


def _line_label(row: dict[str, Any]) -> str:
    loc = "" if row["localization"] == "gt" else f" ({row['localization']})"
    return f"{row['task']} {row['method']}{loc}"


def _order(values: list[Any]) -> list[Any]:
    try:
        return sorted(set(values))
    except TypeError:  # mixed types: keep the file's order
        return list(dict.fromkeys(values))


def sweep_section(b: ReportBuilder, sweeps: list[Path]) -> None:
    """One figure a sweep folder: a column per swept parameter, rows success rate and length
    over the oracle's. With several parameters, each point is the mean over the others."""
    for folder in sweeps:
        sec = b.section(f"Sweep {folder.name}")
        keys, rows = read_sweep_csv(RunFolder(folder).sweep_csv)
        if rows and not keys:
            sec.notes.append(f"{folder}: no swept parameter; its combinations are Table I's rows")
            continue
        if not rows:
            sec.notes.append(f"{folder}: no combination in sweep.csv")
            continue
        labels = list(dict.fromkeys(_line_label(r) for r in rows))
        colours = F.label_colours(labels)
        fig = b.new_figure(3.6 * len(keys) + 1.2, 5.2)
        axes = np.asarray(fig.subplots(2, len(keys), squeeze=False))
        metrics = (("success_rate", "success rate"), ("length_over_oracle", "length / oracle"))
        for col, key in enumerate(keys):
            xs = _order([r[key] for r in rows])
            numeric = all(isinstance(x, int | float) and not isinstance(x, bool) for x in xs)
            pos = {x: (float(x) if numeric else i) for i, x in enumerate(xs)}
            for r_i, (metric, name) in enumerate(metrics):
                ax = axes[r_i, col]
                for label in labels:
                    groups: dict[Any, list[float]] = defaultdict(list)
                    for r in rows:
                        v = r[metric]
                        if _line_label(r) == label and isinstance(v, int | float):
                            if math.isfinite(v):
                                groups[r[key]].append(float(v))
                    pts = [(pos[x], float(np.mean(groups[x]))) for x in xs if groups[x]]
                    if pts:
                        px, py = zip(*pts, strict=True)
                        ax.plot(px, py, "o-", color=colours[label], label=label, lw=1.4, ms=4)
                ax.set_ylabel(name)
                if r_i == 1:
                    ax.set_xlabel(key)
                if not numeric:
                    ax.set_xticks(list(pos.values()), [str(x) for x in xs])
                ax.grid(alpha=0.3)
                if metric == "success_rate":
                    ax.set_ylim(-0.05, 1.05)
        axes[0, 0].legend(fontsize=7, loc="best")
        name = "sweep_" + "".join(c if c.isalnum() or c in "-_" else "_" for c in folder.name)
        b.add_figure(
            sec,
            fig,
            name,
            f"Sweep {folder.name}",
            f"Success rate (top) and mean path length over the oracle's (bottom, successful "
            f"trials) against each swept parameter ({', '.join(keys)}); one line per task and "
            "method. With several parameters each point is the mean over the others' values.",
        )
