"""`mechsyn switch`: a one-actuator rest-to-rest transfer between two stable equilibria, by optimal control."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORCE_OPTION, FORMAT_OPTION, OUT_OPTION, SPEC_ARGUMENT, Format, analyse, check_out, emit
from mechsyn.cli.common import load, progress_bar, say, write_out
from mechsyn.limits import DURATION_RANGE


def switch(
    spec: str = SPEC_ARGUMENT,
    from_: int = typer.Option(..., "--from", metavar="I", help="Start: a stable equilibrium (index of `equilibria`)."),
    to: int = typer.Option(..., "--to", metavar="J", help="Target: another stable equilibrium (index of `equilibria`)."),
    actuator: str = typer.Option(..., metavar="A1|A2|A3", help="The one actuated base joint."),
    max_torque: Optional[float] = typer.Option(None, metavar="N_M", show_default=False,
                                               help="Bound on |torque| (N m); default: the smallest fold torque of "
                                               "I under this actuator (what a quasi-static push needs)."),
    duration: Optional[float] = typer.Option(None, min=DURATION_RANGE[0], max=DURATION_RANGE[1], show_default=False,
                                             help="Duration of the profile (s); default three periods of the slowest "
                                             "mode at I, then twice that if no profile is found."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:  # fmt: skip
    """Find a torque profile at one base joint that takes a spring-3rpr from rest at stable equilibrium I to rest
    at J (least effort, multiple shooting), verify it by simulation, and with --out write it as profile.csv for
    `mechsyn simulate --torque-profile`. Exit 1 when none is found within the bounds. SI units; angles in rad."""
    s = load(spec)
    check_out(out, force)
    from mechsyn.dynamics.switching import spring_model
    from mechsyn.dynamics.transfer import transfer

    model, settings = analyse(lambda: spring_model(s, None, "switch"), spec)
    with progress_bar("optimal control") as advance:
        result = analyse(
            lambda: transfer(model, from_, to, actuator, max_torque, duration, progress=advance, settings=settings),
            spec,
        )

    def files():
        from mechsyn.dynamics.transfer import profile_csv
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import switch_report

        import numpy as np

        caps = [
            ("switch.png", "Torque at the actuator and the simulated pose against time, with the target"),
            ("motion.gif", "The simulated switch, animated (the profile, then free settling)"),
        ]
        sim = result.verification
        leg = int(result.actuator[1]) - 1
        u = np.zeros((len(sim.t), 3))
        u[:, leg] = np.interp(sim.t, result.t, result.torque)  # the profile as simulate reads it
        target = result.target_pose.array.tolist()
        gif = figures.motion_animation(
            model,
            sim.t,
            sim.q,
            u,
            [result.actuator],
            f"{result.mechanism}: equilibrium {result.start} -> {result.to} with {result.actuator}",
            target=target,
        )
        return {
            "result.json": dumps(result),
            "profile.csv": profile_csv(result),
            "switch.png": figures.switch_figure(result),
            "motion.gif": gif,
            "report.md": switch_report(result, caps),
        }

    write_out(out, files, force)

    def table():
        from mechsyn.report.tables import switch_table

        return switch_table(result)

    emit(fmt, result, table)
    if result.status != "reached":
        from mechsyn.report.tables import fold_torques

        e = result.final_error
        folds = ", ".join(f"{t:.6g}" for t in fold_torques(result))
        say(
            "not found",
            "bold red",
            f"no profile within |torque| <= {result.bounds.max_torque:.6g} N m over "
            f"{result.bounds.duration:.4g} s reaches equilibrium {result.to}: the best attempt ends "
            f"{e.position:.3g} m and {e.angle:.3g} rad from it; the quasi-static fold torques of "
            f"{result.start} are {folds or 'outside the torque range'} N m; try a larger --max-torque or --duration",
        )
        raise typer.Exit(1)
