"""One table model, rendered to a rich table for the terminal and to Markdown for report.md, so a table's
columns, units and cells are written once."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from mechsyn.report.text import clean

if TYPE_CHECKING:
    from rich.table import Table


@dataclass(frozen=True)
class Flag:
    """A cell that passes or fails a check: plain when it passes, marked (red on a terminal, bold in Markdown)
    when it does not."""

    text: str
    ok: bool


Cell = str | Flag


@dataclass(frozen=True)
class Grid:
    """A table: its title, column headings (each with its unit where it has one), rows of cells and a caption.
    Cells are text as the user may have written it (names, paths): each renderer makes it safe."""

    title: str
    columns: list[str]
    rows: list[list[Cell]]
    caption: str = ""
    notes: list[str] = field(default_factory=list)  # lines after the table (e.g. the diagnosis of a failed check)

    def rich(self) -> Table:
        """The rich table (no notes: see `rich_notes`)."""
        from rich.markup import escape
        from rich.table import Table

        t = Table(title=escape(clean(self.title, newlines=True)), caption=self.caption or None)
        for col in self.columns:
            t.add_column(col)
        for row in self.rows:
            t.add_row(*(_rich_cell(c) for c in row))
        return t

    def markdown(self) -> list[str]:
        """The Markdown lines: the table, then the notes as a list."""
        lines = ["| " + " | ".join(self.columns) + " |", "|" + "---|" * len(self.columns)]
        lines += ["| " + " | ".join(_markdown_cell(c) for c in row) + " |" for row in self.rows]
        return lines + [""] + ([f"- {n}" for n in self.notes] + [""] if self.notes else [])


def _rich_cell(c: Cell) -> str:
    from rich.markup import escape

    if isinstance(c, Flag):
        return escape(c.text) if c.ok else f"[red]{escape(c.text)}[/]"
    return escape(clean(c, newlines=True))


def _markdown_cell(c: Cell) -> str:
    text = (c.text if isinstance(c, Flag) else clean(c, newlines=True)).replace("|", "\\|")
    return text if not isinstance(c, Flag) or c.ok else f"**{text}**"
