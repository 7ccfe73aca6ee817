"""The one table model: the same cells rendered to rich and to Markdown, user text made safe in both."""

from __future__ import annotations

import io

from rich.console import Console

from mechsyn.report.grid import Flag, Grid


def _rendered(table) -> str:
    out = io.StringIO()
    Console(file=out, width=200, color_system=None).print(table)
    return out.getvalue()


def test_the_same_cells_in_both_renderings():
    grid = Grid(
        title="t [bold]x[/]",
        columns=["name", "value (m)", "ok"],
        rows=[["a|b \x1b[31mred", "1.5", Flag("yes", True)], ["[red]c[/]", "2", Flag("no", False)]],
        notes=["c: why"],
    )
    md = grid.markdown()
    assert md[0] == "| name | value (m) | ok |" and md[1] == "|---|---|---|"
    assert md[2] == "| a\\|b [31mred | 1.5 | yes |"  # a pipe cannot end a cell; the escape character is dropped
    assert md[3] == "| [red]c[/] | 2 | **no** |" and md[-2:] == ["- c: why", ""]
    text = _rendered(grid.rich())
    assert "[red]c[/]" in text and "t [bold]x[/]" in text  # markup in user text is shown, not obeyed
    assert "\x1b" not in text and "a|b [31mred" in text and "value (m)" in text


def test_a_failed_flag_is_marked_on_a_terminal():
    out = io.StringIO()
    Console(file=out, width=80, force_terminal=True, color_system="standard").print(
        Grid(title="t", columns=["ok"], rows=[[Flag("no", False)], [Flag("yes", True)]]).rich()
    )
    text = out.getvalue()
    assert "\x1b[31mno" in text and "\x1b[31myes" not in text
