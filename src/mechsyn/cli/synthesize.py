"""`mechsyn synthesize`: springs and anchors that make target poses stable equilibria."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.synthesis.objectives import Objective
from mechsyn.cli.common import FORCE_OPTION, OUT_OPTION, SPEC_ARGUMENT, analyse, check_out, emit, load
from mechsyn.cli.common import pose, progress_bar, say, warn_all, write_out
from mechsyn.vocabulary import SynthesisFormat as OutFormat
from mechsyn.vocabulary import Vary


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
) -> None:  # fmt: skip
    """Synthesise a spring-3rpr: springs and/or anchors that make the target poses stable equilibria. Writes the
    design as a spec (synthesized.yaml with --out). Exit 1 when the request is not met (the closest design
    is given with its miss), 2 when it cannot be (the reason is said)."""
    s = load(spec)
    targets = [pose(t, "--stable") for t in stable] if stable else None
    check_out(out, force)

    from mechsyn.synthesis.stable_states import synthesize as run

    with progress_bar("synthesis") as advance:
        typed = analyse(
            lambda: run(
                s,
                targets,
                vary.value if vary else None,
                margin,
                only,
                progress=advance,
                objective=objective.value if objective else None,
                min_barrier=min_barrier,
                min_tolerance=min_tolerance,
            ),
            spec,
        )

    def files():
        from mechsyn.model.spring_rpr import SpringRPRModel
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import synthesis_report
        from mechsyn.schema.loader import load_spec

        model = SpringRPRModel.from_spec(load_spec(typed.result_spec))  # the design, as the user gets it
        eqs = typed.equilibria.equilibria
        picked = [a.equilibrium for a in typed.achieved if a.equilibrium is not None]  # ids: places in eqs
        chosen = [eqs[i] for i in picked]
        phi = typed.targets[0][2]
        caps = [
            ("targets.png", "The synthesised platform at each target stable state"),
            ("energy-map.png", f"Spring energy at phi = {phi:g} rad, the targets marked (stars)"),
        ]
        return {
            "result.json": dumps(typed),
            "synthesized.yaml": typed.result_spec,
            "targets.png": figures.stable_overview_figure(
                model, chosen, picked, title="Target stable states of the synthesised design"
            ),
            "energy-map.png": figures.energy_map_figure(model, typed.equilibria, phi, typed.targets),
            "report.md": synthesis_report(typed, caps),
        }

    warn_all(typed.notes)
    write_out(out, files, force)
    if fmt is OutFormat.yaml:
        import sys

        sys.stdout.write(typed.result_spec)
    else:
        from mechsyn.cli.common import Format

        def table():
            from mechsyn.report.tables import synthesis_table

            return synthesis_table(typed)

        emit(Format(fmt.value), typed, table)
    if typed.status != "ok":
        say("not met", "bold red", typed.miss)
        raise typer.Exit(1)
