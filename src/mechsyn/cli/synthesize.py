"""`mechsyn synthesize`: springs and anchors that make target poses stable equilibria."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Optional

import typer

from mechsyn.synthesis.objectives import Objective
from mechsyn.cli.common import (FORCE_OPTION, OUT_OPTION, SPEC_ARGUMENT, analyse, check_out, emit, fail, load, progress_bar,
                                say, warn_all, write_out)


class Vary(str, enum.Enum):
    springs = "springs"
    anchors = "anchors"
    all = "all"


class OutFormat(str, enum.Enum):
    table = "table"
    json = "json"
    yaml = "yaml"


def _pose(text: str) -> list[float]:
    import math

    try:
        v = [float(p) for p in text.split(",")]
    except ValueError:
        v = []
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        raise fail(f"--stable {text!r}: give a pose as X,Y,PHI (m, m, and rad or with --angles deg degrees)")
    from mechsyn.limits import MAX_ANGLE, MAX_COORDINATE
    from mechsyn.report.numbers import angle_from_user

    v[2] = angle_from_user(v[2])
    if max(abs(v[0]), abs(v[1])) > MAX_COORDINATE or abs(v[2]) > MAX_ANGLE:
        raise fail(f"--stable {text!r}: outside mechsyn's supported range (|x|, |y| <= {MAX_COORDINATE:g} m, "
                   f"|phi| <= {MAX_ANGLE:g} rad)")
    return v


def synthesize(
    spec: str = SPEC_ARGUMENT,
    stable: Optional[list[str]] = typer.Option(None, "--stable", metavar="X,Y,PHI", show_default=False,
                                               help="A target pose (m, m, rad) to make a stable equilibrium; repeat "
                                               "for several. Default: the spec's synthesis.stable."),
    vary: Optional[Vary] = typer.Option(None, show_default=False, help="What may change: the springs' stiffness and "
                                        "free length, the anchors (base and platform), or all. Default: "
                                        "synthesis.vary, else anchors."),
    margin: Optional[float] = typer.Option(None, min=1e-300, max=1e12, show_default=False,
                                           help="Least eigenvalue of the Hessian at every target, rotations scaled by "
                                           "the frame length (N/m). Default: synthesis.margin, else 0.01 x the "
                                           "largest stiffness."),
    only: Optional[bool] = typer.Option(None, "--only/--not-only", show_default=False,
                                        help="No stable equilibrium besides the targets (checked with the complete "
                                        "equilibrium set)."),
    objective: Optional[Objective] = typer.Option(None, show_default=False, help="What to maximise once the targets "
                                                  "are stable: margin (nothing more: the least change), barrier (the "
                                                  "targets' smallest energy barrier, J) or tolerance (their smallest "
                                                  "relative distance to a fold). Default: synthesis.objective, else "
                                                  "barrier."),
    min_barrier: Optional[float] = typer.Option(None, min=1e-300, max=1e12, show_default=False, metavar="E",
                                                help="Every target's energy barrier at least E (J); exit 1 when the "
                                                "design misses it."),
    min_tolerance: Optional[float] = typer.Option(None, min=1e-300, max=10, show_default=False, metavar="T",
                                                  help="Every target's nearest fold at least T away (a relative change: "
                                                  "of the value for a stiffness or free length, of the frame length "
                                                  "for an anchor coordinate); exit 1 when the design misses it."),
    fmt: OutFormat = typer.Option(OutFormat.table, "--format", "-f", help="table, json, or yaml (the synthesised spec "
                                  "alone on stdout)."),
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:
    """Synthesise a spring-3rpr: springs and/or anchors that make the target poses stable equilibria. Writes the
    design as a spec (synthesized.yaml with --out). Exit 1 when the request is not met (the closest design
    is given with its miss), 2 when it cannot be (the reason is said)."""
    s = load(spec)
    targets = [_pose(t) for t in stable] if stable else None
    check_out(out, force)

    from mechsyn.synthesis.stable_states import synthesize as run

    with progress_bar("synthesis") as advance:
        typed = analyse(lambda: run(s, targets, vary.value if vary else None, margin, only, progress=advance,
                                    objective=objective.value if objective else None, min_barrier=min_barrier,
                                    min_tolerance=min_tolerance), spec)
    from mechsyn.report.jsonify import plain

    result = plain(typed)

    def files():
        from mechsyn.model.spring_rpr import SpringRPRModel
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import synthesis_report
        from mechsyn.schema.loader import load_spec

        model = SpringRPRModel.from_spec(load_spec(result["result_spec"]))  # the design, as the user gets it
        eqs = typed.equilibria.equilibria
        picked = [a["equilibrium"] for a in result["achieved"] if a["equilibrium"] is not None]  # ids: places in eqs
        chosen = [eqs[i] for i in picked]
        phi = result["targets"][0][2]
        caps = [("targets.png", "The synthesised platform at each target stable state"),
                ("energy-map.png", f"Spring energy at phi = {phi:g} rad, the targets marked (stars)")]
        return {"result.json": dumps(result), "synthesized.yaml": result["result_spec"],
                "targets.png": figures.stable_overview_figure(model, chosen, picked,
                                                              title="Target stable states of the synthesised design"),
                "energy-map.png": figures.energy_map_figure(model, typed.equilibria, phi, result["targets"]),
                "report.md": synthesis_report(result, caps)}

    warn_all(result["notes"])
    write_out(out, files, force)
    if fmt is OutFormat.yaml:
        import sys

        sys.stdout.write(result["result_spec"])
    else:
        from mechsyn.cli.common import Format

        emit(Format(fmt.value), result, lambda: _table(result))
    if result["status"] != "ok":
        say("not met", "bold red", result["miss"])
        raise typer.Exit(1)


def _table(result: dict):
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    from mechsyn.report.numbers import num
    from mechsyn.report.synthesis import fold_text, objective_line
    from mechsyn.report.tables import user

    obj = result["objective"]
    t = Table(title=f"{user(result['mechanism'])}: synthesis ({result['vary']} varied, objective {obj['name']}): "
              f"{result['status']}")
    from mechsyn.report.numbers import ang, angle_unit

    for col in ("target", "x (m)", "y (m)", f"phi ({angle_unit()})", "equilibrium", "distance (m)", "min eigenvalue (N/m)",
                "barrier (J)", "nearest fold"):
        t.add_column(col, justify="right")
    rob = {r["target"]: r for r in result["robustness"]}
    for a in result["achieved"]:
        r = rob.get(a["target"])
        near = r["nearest"] if r else None
        fold = fold_text(near)
        x, y, phi = a["target_pose"]
        t.add_row(str(a["target"]), num(x, ".6f"), num(y, ".6f"), ang(phi, ".6f"),
                  "none" if a["equilibrium"] is None else str(a["equilibrium"]), num(a["distance"], ".1e"),
                  num(a["min_eigenvalue"], ".4g"),
                  "none" if a.get("barrier") is None else f"{num(a['barrier'], '.3g')} -> {a['barrier_to']}", fold)
    eqs = result["equilibria"]["equilibria"]
    lines = [f"the design has {len(eqs)} equilibria, {sum(e['stable'] for e in eqs)} stable; margin asked "
             f"{num(result['margin'], '.4g')} N/m; {result['iterations']} optimiser iterations"]
    lines.append(objective_line(obj))
    if result["miss"]:
        lines.append(f"miss: {result['miss']}")
    return Group(t, Text("\n".join(lines)))
