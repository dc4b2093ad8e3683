"""A map run with per-frame plans (`gpnav plan --frames`) as a flip-book: an animated GIF of the
traversability panel with the RRT* tree and path of each frame (``plan_figure.draw_plan``, drawn
from the stored plan, not planned again), and a plot of each frame's outcome and plan time along
the run. The GIF is written with Pillow and embedded in report.html like the PNGs.
"""

from __future__ import annotations

import io
from typing import TYPE_CHECKING, Any

import numpy as np

from gpnav.atomic import read_json_object
from gpnav.errors import InputError
from gpnav.mapping.local_map import LocalMap
from gpnav.planning.document import goal_to_map, plan_result_from_document
from gpnav.reporting.runs import MapRun, RunSet
from gpnav.runs.folder import RunFolder

if TYPE_CHECKING:
    from gpnav.reporting.builder import ReportBuilder

MAX_FRAMES = 120  # at most this many images in a flip-book (evenly spaced over the run)
FRAME_MS = 250  # display time of each image
FRAME_SIZE_IN = (5.0, 4.2)
FRAME_DPI = 80
OUTCOMES = ("goal", "subgoal", "no traversable path", "no map")  # bottom to top in the plot
OUTCOME_COLOURS = ("tab:green", "tab:orange", "tab:red", "tab:grey")


def read_plan_docs(run: MapRun) -> tuple[list[dict[str, Any]], list[str]]:
    """The per-frame plan documents of ``run`` in frame order, and a note for each unreadable."""
    docs, notes = [], []
    for path in run.plan_paths:
        try:
            docs.append(read_json_object(path))
        except InputError as exc:
            notes.append(f"{run.path.name}: unreadable plan {path.name} ({exc})")
    return docs, notes


def pick_evenly(n: int, at_most: int) -> list[int]:
    """Indices of at most ``at_most`` of ``n`` items, evenly spaced, first and last kept."""
    if n <= at_most:
        return list(range(n))
    return sorted({int(round(v)) for v in np.linspace(0, n - 1, at_most)})


def _frame_image(local_map: LocalMap, doc: dict[str, Any], title: str) -> Any:
    """One flip-book image (a Pillow RGB image): ``draw_plan`` of the stored plan."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from PIL import Image

    from gpnav.figures.plan_figure import draw_plan

    result = plan_result_from_document(doc, local_map)
    goal = doc.get("goal_map")
    if goal is None:
        goal = goal_to_map(tuple(doc["goal"]), local_map, str(doc["frame"]))
    fig = Figure(figsize=FRAME_SIZE_IN, dpi=FRAME_DPI)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    draw_plan(ax, local_map, result, (float(goal[0]), float(goal[1])))
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    canvas.draw()
    width, height = canvas.get_width_height()
    return Image.frombuffer("RGBA", (width, height), canvas.buffer_rgba()).convert("RGB")


def flipbook_gif(run: MapRun, docs: list[dict[str, Any]], at_most: int = MAX_FRAMES) -> bytes:
    """The GIF of ``docs`` (at most ``at_most`` images, evenly spaced), each drawn on its map
    frame ``run.path/frames/frame_NNNNNN.npz``. ``InputError`` when a map frame is missing."""
    images = []
    chosen = pick_evenly(len(docs), at_most)
    for k in chosen:
        doc = docs[k]
        index = int(doc.get("frame_index", doc.get("map_frame_index", -1)))
        local_map = LocalMap.load(RunFolder(run.path).frames.path(index))
        status = str(doc.get("status", "?"))
        images.append(_frame_image(local_map, doc, f"frame {index}: {status}"))
    if not images:
        raise InputError("no plan to draw", run.path)
    from PIL import Image

    palette = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=255) for im in images]
    buf = io.BytesIO()
    palette[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=palette[1:],
        duration=FRAME_MS,
        loop=0,
        disposal=1,
    )
    return buf.getvalue()


def frame_rows(run: MapRun, docs: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per-frame rows (frame_index, outcome, plan_time_s, map_time_s...): plans/summary.json's
    when it is there (it also lists frames that had no map), else from the plan documents."""
    rows = (run.plan_summary or {}).get("frames")
    if isinstance(rows, list) and rows:
        return [r for r in rows if isinstance(r, dict) and "frame_index" in r]
    return [
        {
            "frame_index": int(d.get("frame_index", d.get("map_frame_index", -1))),
            "outcome": d.get("status"),
            "plan_time_s": d.get("time_s"),
            "map_time_s": d.get("map_time_s"),
        }
        for d in docs
    ]


def draw_outcomes(ax_outcome: Any, ax_time: Any, rows: list[dict[str, Any]]) -> None:
    """Top: each frame's outcome; bottom: its plan time (and map time when recorded), ms."""
    index = np.array([int(r["frame_index"]) for r in rows])
    for level, (name, colour) in enumerate(zip(OUTCOMES, OUTCOME_COLOURS, strict=True)):
        mask = np.array([r.get("outcome") == name for r in rows], dtype=bool)
        if mask.any():
            ax_outcome.scatter(index[mask], np.full(mask.sum(), level), c=colour, s=14, label=name)
    ax_outcome.set_yticks(range(len(OUTCOMES)), [o.replace("traversable ", "") for o in OUTCOMES])
    ax_outcome.set_ylim(-0.6, len(OUTCOMES) - 0.4)
    ax_outcome.set_title("Outcome of each frame's plan")
    ax_outcome.grid(True, axis="x", alpha=0.3)
    for key, label, style in (("plan_time_s", "plan", "-o"), ("map_time_s", "map", "-s")):
        pairs = [(int(r["frame_index"]), r.get(key)) for r in rows if r.get(key) is not None]
        if pairs:
            x, t = np.array(pairs, dtype=float).T
            ax_time.plot(x, t * 1e3, style, markersize=3, linewidth=1, label=label)
    from matplotlib.ticker import MaxNLocator

    ax_time.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax_time.set_xlabel("frame")
    ax_time.set_ylabel("time (ms)")
    ax_time.set_title("Time per frame")
    ax_time.grid(True, alpha=0.3)
    if ax_time.get_legend_handles_labels()[0]:
        ax_time.legend(fontsize=8)


def flipbook_section(b: ReportBuilder, runs: RunSet) -> None:
    """Add the flip-book and the outcome plot of every map run that holds per-frame plans."""
    sec = b.section("Plans along the run: flip-book of per-frame plans")
    with_plans = [run for run in runs.maps if run.plan_paths]
    if not with_plans:
        sec.notes.append("no map run with per-frame plans (gpnav plan --frames)")
        return
    for run in with_plans:
        docs, notes = read_plan_docs(run)
        sec.notes += notes
        if not docs:
            continue
        try:
            gif = flipbook_gif(run, docs)
        except InputError as exc:
            sec.notes.append(f"{run.path.name}: flip-book skipped ({exc})")
        else:
            shown = min(len(docs), MAX_FRAMES)
            every = "" if shown == len(docs) else f" ({shown} of {len(docs)}, evenly spaced)"
            b.add_image(
                sec,
                gif,
                f"flipbook_{run.path.name}",
                f"Flip-book of {run.path.name}",
                f"The traversability map of each planned frame{every} with the RRT* tree, edge "
                "(black) and frontier (green) nodes, the path and the goal in the map frame, "
                f"{FRAME_MS} ms an image.",
                suffix="gif",
            )
        rows = frame_rows(run, docs)
        fig = b.new_figure(8.0, 4.6)
        ax_outcome, ax_time = fig.subplots(2, 1, sharex=True)
        draw_outcomes(ax_outcome, ax_time, rows)
        counts = {o: sum(r.get("outcome") == o for r in rows) for o in OUTCOMES}
        told = ", ".join(f"{n} {o}" for o, n in counts.items() if n)
        b.add_figure(
            sec,
            fig,
            f"plan_outcomes_{run.path.name}",
            f"Per-frame plans of {run.path.name}",
            f"Outcome of the plan of each frame ({told}) and the time planning (and mapping, "
            "where recorded) took, along the run.",
        )
