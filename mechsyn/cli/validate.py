"""`mechsyn validate`: check specs and summarise them."""

from __future__ import annotations

import typer

from mechsyn.cli.common import FORMAT_OPTION, Format, emit, load


def validate(
    specs: list[str] = typer.Argument(..., help="Spec files (YAML), or - for stdin."),
    fmt: Format = FORMAT_OPTION,
) -> None:
    """Validate spec files and summarise each mechanism (SI units, angles in rad). Exit 2 on any bad spec."""
    from mechsyn.model.summary import summarize
    from mechsyn.report.jsonify import plain

    loaded, failed = [], False
    for s in specs:
        try:
            loaded.append(plain(summarize(load(s))))
        except typer.Exit:
            failed = True
    if loaded:
        from mechsyn.report.tables import summary_table

        def tables():
            from rich.console import Group

            return Group(*[summary_table(x) for x in loaded])

        emit(fmt, loaded[0] if len(specs) == 1 else loaded, tables)
    if failed:
        raise typer.Exit(2)
