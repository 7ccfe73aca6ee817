"""`mechsyn dof`: Gruebler-Kutzbach mobility checked numerically."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.limits import MAX_ANGLE, MAX_COORDINATE
from mechsyn.cli.common import (FORCE_OPTION, FORMAT_OPTION, OUT_OPTION, SPECS_ARGUMENT, Format, check_failed,
                                check_out, emit, fail, load_each, write_out)


def _pose(text: str | None):
    if text is None:
        return None
    try:
        vals = tuple(float(v) for v in text.split(","))
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(abs(v) < float("inf") for v in vals):
        raise fail(f"--pose takes three finite numbers X,Y,PHI (m, m, and rad or with --angles deg degrees), got {text!r}")
    from mechsyn.report.numbers import angle_from_user

    vals = (vals[0], vals[1], angle_from_user(vals[2]))
    if max(abs(vals[0]), abs(vals[1])) > MAX_COORDINATE or abs(vals[2]) > MAX_ANGLE:
        raise fail(f"--pose {text}: outside mechsyn's supported range (|x|, |y| <= {MAX_COORDINATE:g} m, "
                   f"|phi| <= {MAX_ANGLE:g} rad)")
    return vals


def dof(
    specs: list[str] = SPECS_ARGUMENT,
    pose: Optional[str] = typer.Option(None, help="Pose X,Y,PHI (m, m, rad) for spring-3rpr / 3rrr; default: the spec's home."),
    balanced: bool = typer.Option(False, "--balanced", help="3rrr: the balanced mechanism (auxiliary parallelograms "
                                  "from balance.parallelogram and counter-rotation gear pairs) instead of the plain one."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the numeric mobility differs from Gruebler-Kutzbach."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:
    """Mobility: Gruebler-Kutzbach count versus the rank of the closure-constraint Jacobian.

    JSON: a list with one object per SPEC, in the order given ({"spec", "gruebler", "numeric", "agree", ...}),
    or {"spec", "error"} for a spec that could not be analysed (then the exit code is 2).
    """
    from mechsyn.mobility import mobility

    q = _pose(pose)
    check_out(out, force)

    def one(spec):
        if balanced:
            from mechsyn.balance.counterrotation import balanced_mobility

            return balanced_mobility(spec, pose=q)
        return mobility(spec, q)

    data, failed = load_each(specs, one)
    results = [o.result for o in data if o.result is not None]
    documents = [o.document for o in data]

    def files():
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import mobility_report

        return {"result.json": dumps(documents), "report.md": mobility_report(results)}

    if results:
        write_out(out, files, force)

    def table():
        from mechsyn.report.tables import mobility_table

        return mobility_table(results)

    if results or fmt is Format.json:
        emit(fmt, documents, table)
    if failed:
        raise typer.Exit(2)
    disagree = [o for o in data if o.result is not None and not o.result.agree]
    if check and disagree:
        first, r = disagree[0], disagree[0].result
        assert r is not None
        raise check_failed(f"mobility of {first.spec}", f"numeric {r.numeric} != Gruebler-Kutzbach {r.gruebler}"
                           + (f" ({len(disagree)} of {len(results)} specs disagree)" if len(results) > 1 else ""),
                           "equal counts")
