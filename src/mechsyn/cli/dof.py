"""`mechsyn dof`: Gruebler-Kutzbach mobility checked numerically."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORCE_OPTION, FORMAT_OPTION, OUT_OPTION, SPECS_ARGUMENT, Format, check_failed, check_out
from mechsyn.cli.common import emit, load_each, write_out
from mechsyn.cli.common import pose as pose_of


def dof(
    specs: list[str] = SPECS_ARGUMENT,
    pose: Optional[str] = typer.Option(None, help="Pose X,Y,PHI (m, m, rad) for spring-3rpr / 3rrr; default: the spec's home."),
    balanced: bool = typer.Option(False, "--balanced", help="3rrr: the balanced mechanism (auxiliary parallelograms "
                                  "from balance.parallelogram and counter-rotation gear pairs) instead of the plain one."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the numeric mobility differs from Gruebler-Kutzbach."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:  # fmt: skip
    """Mobility: Gruebler-Kutzbach count versus the rank of the closure-constraint Jacobian.

    JSON: a list with one object per SPEC, in the order given ({"spec", "gruebler", "numeric", "agree", ...}),
    or {"spec", "error"} for a spec that could not be analysed (then the exit code is 2).
    """
    from mechsyn.mobility import mobility

    q = None if pose is None else tuple(pose_of(pose, "--pose"))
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
        raise check_failed(
            f"mobility of {first.spec}",
            f"numeric {r.numeric} != Gruebler-Kutzbach {r.gruebler}"
            + (f" ({len(disagree)} of {len(results)} specs disagree)" if len(results) > 1 else ""),
            "equal counts",
        )
