"""`mechsyn dof`: Gruebler-Kutzbach mobility checked numerically."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORMAT_OPTION, OUT_OPTION, Format, emit, fail, guard, load, write_out


def _pose(text: str | None):
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(abs(v) < float("inf") for v in vals):
        raise fail(f"--pose takes three finite numbers X,Y,PHI (m, m, rad), got {text!r}")
    return vals


def dof(
    specs: list[str] = typer.Argument(..., help="Spec files (YAML), or - for stdin."),
    pose: Optional[str] = typer.Option(None, help="Pose X,Y,PHI (m, m, rad) for spring-3rpr / 3rrr; default: the spec's home."),
    balanced: bool = typer.Option(False, "--balanced", help="3rrr: the balanced mechanism (auxiliary parallelograms "
                                  "from balance.parallelogram and counter-rotation gear pairs) instead of the plain one."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the numeric mobility differs from Gruebler-Kutzbach."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
) -> None:
    """Mobility: Gruebler-Kutzbach count versus the rank of the closure-constraint Jacobian.

    JSON: one object per spec ({"gruebler", "numeric", "agree", ...}); a list when several specs are given.
    """
    from mechsyn.mobility import mobility
    from mechsyn.report.jsonify import plain

    q = _pose(pose)

    def one(path: str):
        spec = load(path)
        if balanced:
            from mechsyn.balance.counterrotation import balanced_mobility

            return balanced_mobility(spec)
        return mobility(spec, q)

    results = [plain(guard(lambda s=s: one(s), s)) for s in specs]
    data = results[0] if len(results) == 1 else results

    def files():
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import mobility_report

        return {"result.json": dumps(data), "report.md": mobility_report(results)}

    write_out(out, files)

    def table():
        from mechsyn.report.tables import mobility_table

        return mobility_table(results)

    emit(fmt, data, table)
    if check and not all(r["agree"] for r in results):
        raise typer.Exit(1)
