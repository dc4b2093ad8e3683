"""`gpnav info INPUT`: what a scan input holds and what gpnav would use from it."""

from __future__ import annotations

import typer

from gpnav_cli.common import cli_errors, console, input_argument, topic_option


@cli_errors
def info(
    input: str = input_argument(),
    topic: str | None = topic_option(),
    max_frames: int = typer.Option(
        50, "--max-frames", min=0, help="Frames read for point statistics (0: all)."
    ),
) -> None:
    """Topics with types and counts, the cloud topic and attitude source gpnav would use, the
    frame count and point statistics."""
    from rich.table import Table

    from gpnav.ingest.sources import inspect_input

    summary = inspect_input(input, topic, max_frames)
    console.print(f"[bold]{summary['path']}[/bold]: {summary['kind']}, {summary['frames']} frames")
    if "topics" in summary:
        table = Table("topic", "type", "messages", "used as", title="topics")
        for t in summary["topics"]:
            use = ""
            if t["name"] == summary["cloud_topic"]:
                use = "cloud"
            elif t["name"] in summary["attitude_topics"]:
                use = "attitude"
            table.add_row(t["name"], t["type"], str(t["count"]), use)
        console.print(table)
        console.print(f"cloud topic: {summary['cloud_topic']} (frame {summary['frame_id'] or '?'})")
    else:
        console.print(f"formats: {', '.join(summary['formats'])}; order: {summary['order']}")
    console.print(f"attitude: {summary['attitude_source']}")
    stats = summary["points"]
    if stats["frames_read"] == 0:
        return
    table = Table("statistic", "value", title=f"points over {stats['frames_read']} frames")
    for key in ("points_min", "points_median", "points_max"):
        table.add_row(key.replace("_", " "), f"{stats[key]:g}")
    for key in ("x_m", "y_m", "z_m"):
        lo, hi = stats[key]
        table.add_row(f"{key[0]} range (m)", f"{lo:.2f} .. {hi:.2f}")
    table.add_row("max range (m)", f"{stats['max_range_m']:.2f}")
    console.print(table)
