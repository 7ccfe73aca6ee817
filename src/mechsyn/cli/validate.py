"""`mechsyn validate`: check specs and summarise them."""

from __future__ import annotations

import typer

from mechsyn.cli.common import FORMAT_OPTION, SPECS_ARGUMENT, Format, emit, load_each


def validate(
    specs: list[str] = SPECS_ARGUMENT,
    fmt: Format = FORMAT_OPTION,
) -> None:
    """Validate spec files and summarise each mechanism with every default resolved (SI units, angles in rad).

    JSON: a list with one object per SPEC ({"spec", "name", "type", ...}, or {"spec", "error"}). Exit 2 when any
    spec is bad."""
    from mechsyn.model.summary import summarize

    data, failed = load_each(specs, summarize)
    loaded = [o.result for o in data if o.result is not None]

    def tables():
        from rich.console import Group

        from mechsyn.report.tables import summary_table

        return Group(*[summary_table(x) for x in loaded])

    if loaded or fmt is Format.json:
        emit(fmt, [o.document for o in data], tables)
    if failed:
        raise typer.Exit(2)
