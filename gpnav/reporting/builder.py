"""The report under construction: sections of figures, tables and notes, and the builder that
writes each figure (PNG + PDF) and table as it is made. The report's parts (``gpnav.reporting``'s
figure and section modules) add to it; ``gpnav.reporting.report`` renders it."""

from __future__ import annotations

import io
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gpnav.atomic import write_bytes, write_with
from gpnav.reporting.tables import Table, write_table

DPI = 130


@dataclass
class FigureItem:
    """A rendered figure: file stem, caption and the image bytes embedded in the HTML (a PNG,
    or another ``suffix``: the flip-book's GIF)."""

    name: str
    title: str
    caption: str
    png: bytes
    suffix: str = "png"
    files: str = "png|.pdf"  # the files written, as the HTML names them: figures/NAME.<files>


@dataclass
class Section:
    """A report section: its figures, tables, findings (sentences said of the tables) and notes
    (what was skipped and why)."""

    title: str
    figures: list[FigureItem] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    findings: list[str] = field(default_factory=list)


class ReportBuilder:
    """Collects sections and writes each figure (PNG + PDF) as it is made."""

    def __init__(self, out_dir: Path) -> None:
        from matplotlib.figure import Figure

        self._figure_cls = Figure
        self.out_dir = out_dir
        self.sections: list[Section] = []
        self.figure_paths: list[Path] = []
        self.table_paths: list[Path] = []

    def section(self, title: str) -> Section:
        s = Section(title)
        self.sections.append(s)
        return s

    def new_figure(self, width_in: float, height_in: float) -> Any:
        return self._figure_cls(figsize=(width_in, height_in), layout="constrained")

    def add_figure(self, section: Section, fig: Any, name: str, title: str, caption: str) -> None:
        """Save ``fig`` as figures/NAME.png and .pdf and add it to ``section``."""
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=DPI)
        png = buf.getvalue()
        png_path = self.out_dir / "figures" / f"{name}.png"
        pdf_path = png_path.with_suffix(".pdf")
        write_bytes(png_path, png)
        fig.set_layout_engine("none")  # keep the layout the PNG got; do not solve it again
        write_with(pdf_path, lambda tmp: fig.savefig(tmp, format="pdf"))
        self.figure_paths += [png_path, pdf_path]
        section.figures.append(FigureItem(name, title, caption, png))

    def add_image(
        self, section: Section, data: bytes, name: str, title: str, caption: str, suffix: str
    ) -> None:
        """Save ready-made image bytes as figures/NAME.SUFFIX and add them to ``section``."""
        path = self.out_dir / "figures" / f"{name}.{suffix}"
        write_bytes(path, data)
        self.figure_paths.append(path)
        section.figures.append(FigureItem(name, title, caption, data, suffix, suffix))

    def add_table(self, section: Section, table: Table) -> None:
        self.table_paths += write_table(table, self.out_dir / "tables")
        section.tables.append(table)

    @property
    def skipped(self) -> list[str]:
        return [f"{s.title}: {n}" for s in self.sections for n in s.notes]
