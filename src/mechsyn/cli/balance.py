"""`mechsyn balance`: reactionless 3-RRR design and its verification."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.balance.objectives import BalanceObjective
from mechsyn.vocabulary import BalanceMethod as Method
from mechsyn.cli.common import FORCE_OPTION, FORMAT_OPTION, OUT_OPTION, SPEC_ARGUMENT, Format, analyse, check_failed
from mechsyn.cli.common import check_out, emit, fail, load, progress_bar, warn_all, write_out


TORQUE_TITLE = "Base actuator torques along the verification motion (no gravity)"
PLANNED_TORQUE_TITLE = "Base actuator torques along the planned (momentum-preserving) motion (no gravity)"


def balance(
    spec: str = SPEC_ARGUMENT,
    method: Method = typer.Option(Method.counterrotation, help="counterrotation: parallelograms plus rotors; "
                                  "trajectory: parallelograms, no rotors, a momentum-preserving phi(t)."),
    samples: int = typer.Option(401, min=11, max=200_001, help="Time samples of the verification motion."),
    tol: float = typer.Option(1e-9, min=0.0, max=1.0, help="--check threshold on the balanced/unbalanced shaking ratio."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the shaking ratio exceeds --tol."),
    animate: bool = typer.Option(False, "--animate", help="trajectory: also write motion.gif (the planned motion, "
                                 "to scale, counterweights included) to --out."),
    optimize: bool = typer.Option(False, "--optimize", help="Search the free parameters (m4, a1, a2, and the gear "
                                  "ratio for counterrotation) within balance.optimize.bounds for the cheapest "
                                  "reactionless design; with --out also writes balanced.yaml, the chosen design."),
    objective: Optional[BalanceObjective] = typer.Option(None, help="With --optimize: minimise the added mass (kg), the "
                                                  "added inertia (kg m^2) or the peak actuator torque (N m), or return "
                                                  "the Pareto front of all three. Default: balance.optimize.objective, "
                                                  "else mass.", show_default=False),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:  # fmt: skip
    """Make a 3rrr spec reactionless (no shaking force or moment on the base) and verify it by inverse
    dynamics along balance.trajectory. Lengths m, masses kg, inertias kg m^2, angles rad."""

    s = load(spec)
    if animate and (method is not Method.trajectory or out is None):
        raise fail("--animate needs --method trajectory and --out DIR")
    if objective is not None and not optimize:
        raise fail("--objective needs --optimize")
    check_out(out, force)
    from mechsyn.balance.counterrotation import CounterRotationResult, ShakingCheck, inputs
    from mechsyn.balance.trajectory import TrajectoryResult

    model, settings = analyse(lambda: inputs(s, None), spec)  # the model, built once

    result: CounterRotationResult | TrajectoryResult
    chosen_yaml = None
    if optimize:
        from mechsyn.balance.optimize import optimized

        with progress_bar("optimising") as advance:
            done = analyse(
                lambda: optimized(s, method.value, objective.value if objective else None, samples, advance), spec
            )
        result, chosen_yaml = done.result, done.spec
    elif method is Method.counterrotation:
        from mechsyn.balance.counterrotation import counterrotation

        result = analyse(lambda: counterrotation(model, settings, samples=samples), spec)
    else:
        from mechsyn.balance.trajectory import plan

        result = analyse(lambda: plan(model, settings, samples=samples), spec)

    def files():
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import balance_report, trajectory_report

        th = model.joint_angles(model.home)
        out_files: dict = {"result.json": dumps(result)}
        if chosen_yaml is not None:
            out_files["balanced.yaml"] = chosen_yaml
        opt_caps = []
        if result.optimization is not None and result.optimization.objective == "pareto":
            out_files["pareto.png"] = figures.pareto_figure(result.optimization)
            opt_caps = [
                ("pareto.png", "Pareto front of the reactionless designs: added mass, added inertia, peak torque")
            ]
        if isinstance(result, CounterRotationResult):
            out_files["leg.png"] = figures.balanced_leg_figure(model, result, th)
            out_files["mechanism.png"] = figures.balanced_mechanism_figure(model, result, model.home, th)
            out_files["shaking.png"] = figures.shaking_figure(
                result.samples, "Shaking on the base: balanced vs original"
            )
            out_files["torques.png"] = figures.torque_figure(result.samples, TORQUE_TITLE)
            caps = [
                ("leg.png", "Balanced leg 1 to scale"),
                ("mechanism.png", "Whole mechanism"),
                ("shaking.png", "Shaking force and moment against time"),
                ("torques.png", "Actuator torques, balanced vs original"),
            ]
            out_files["report.md"] = balance_report(result, caps + opt_caps)
        else:
            out_files.update(figures.trajectory_figures(model, result, animate=animate))
            out_files["torques.png"] = figures.torque_figure(result.samples, PLANNED_TORQUE_TITLE)
            caps = [
                (
                    "phi-x.png",
                    "Platform orientation phi along the path: momentum-preserving plan vs linear interpolation",
                ),
                ("joints.png", "Joint angles and rates of the planned motion"),
                ("shaking.png", "Shaking moment and force on the base: planned vs normal motion"),
                ("torques.png", "Actuator torques along the planned motion, balanced vs original"),
            ]
            out_files["report.md"] = trajectory_report(
                result, caps + opt_caps, animation="motion.gif" if animate else None
            )
        return out_files

    warn_all(result.warnings + (result.optimization.warnings if result.optimization is not None else []))
    write_out(out, files, force)

    def table():
        from mechsyn.report.tables import balance_table

        return balance_table(result)

    emit(fmt, result, table)
    v = result.verification
    if check and not v.ratio <= tol:
        if isinstance(v, ShakingCheck):
            what = "shaking ratio balanced/original, worst of force and moment: " + (
                "force" if v.force_ratio >= v.moment_ratio else "moment"
            )
        else:
            what = "shaking moment ratio planned/normal motion"
        raise check_failed(what, f"{v.ratio:.3e}", f"--tol {tol:g}")
