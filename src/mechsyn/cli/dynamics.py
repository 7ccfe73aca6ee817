"""`mechsyn simulate` and `mechsyn control` for the spring 3-RPR."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Optional

import typer

from mechsyn.cli.common import FORCE_OPTION, FORMAT_OPTION, OUT_OPTION, SPEC_ARGUMENT, Format, check_failed, check_out
from mechsyn.cli.common import emit, fail, analyse, load, numbers, pose, progress_bar, warn_all, write_out
from mechsyn.limits import DURATION_RANGE

if TYPE_CHECKING:
    from mechsyn.dynamics.control import LinearisedModels


SAMPLES_OPTION = typer.Option(501, min=2, max=100_001, help="Output samples (2 to 100,001).")
RTOL_OPTION = typer.Option(None, help="Integrator relative tolerance (default: spec analysis.simulation.rtol, 1e-10).")
ATOL_OPTION = typer.Option(None, help="Integrator absolute tolerance (default: spec analysis.simulation.atol, 1e-12).")

# the figures of each command's report.md, with their captions
CAPTIONS = {
    "simulate": {
        "motion.png": "Pose and energy against time",
        "path.png": "Platform path",
        "motion.gif": "The motion, animated",
    },
    "control": {
        "angles.png": "Angles against time",
        "path.png": "Platform path",
        "motion.gif": "The controlled motion, animated",
    },
}


def _spring_spec(spec_arg: str):
    from mechsyn.schema.models import SpringRPR

    s = load(spec_arg)
    if not isinstance(s.mechanism, SpringRPR):
        raise fail(f"{spec_arg}: mechanism.type: this command needs type spring-3rpr (got {s.mechanism.type})")
    return s


def _model(s):
    """The spec's model, built once for the command."""
    from mechsyn.model.spring_rpr import SpringRPRModel

    return SpringRPRModel.from_spec(s)


def _equilibria(s, model):
    from mechsyn.statics.equilibria import SearchSettings, equilibria

    return equilibria(model, SearchSettings.of(s)).equilibria


def _pose_of(text: str, eqs, what: str) -> list[float]:
    """An equilibrium index of the `equilibria` result, or a pose X,Y,PHI."""
    if "," in text:
        return pose(text, what)
    try:
        i = int(text)
    except ValueError:
        raise fail(f"{what} takes an equilibrium index or a pose X,Y,PHI, got {text!r}") from None
    if not 0 <= i < len(eqs):
        raise fail(f"{what}: equilibrium {i} does not exist (the equilibria result has {len(eqs)}: 0..{len(eqs) - 1})")
    return eqs[i].pose.array.tolist()


def _require_stable_target(text: str, q: list[float], eqs) -> None:
    """Refuse (exit 2, before integrating) a target that is an equilibrium other than a stable one: the
    controller would have to hold the platform on a saddle, where the decoupling matrix may turn singular."""
    import math

    for i, e in enumerate(eqs):
        p = e.pose
        near = (
            math.hypot(p.x - q[0], p.y - q[1]) <= 1e-9 * max(1.0, abs(q[0]), abs(q[1]))
            and abs(math.remainder(p.phi - q[2], 2 * math.pi)) <= 1e-9
        )
        if near and not e.stable:
            kind = "degenerate" if e.degenerate else f"a saddle of index {e.index}"
            raise fail(
                f"--to {text}: equilibrium {i} is not stable ({kind}); the stable ones are "
                f"{', '.join(str(k) for k, x in enumerate(eqs) if x.stable) or 'none'}"
            )


MAX_PROFILE_BYTES = 16 * 2**20  # a torque profile of about 400,000 rows


def _read_profile(path: Path):
    """Read a torque profile CSV (optional header line); bad rows -> exit 2 naming file and line."""
    import numpy as np

    if path.exists() and not path.is_file():
        raise fail(f"{path}: the torque profile is not a regular file (a FIFO, device or socket)")
    try:
        with path.open("rb") as fh:
            raw = fh.read(MAX_PROFILE_BYTES + 1)
        if len(raw) > MAX_PROFILE_BYTES:
            raise fail(f"{path}: the torque profile is larger than {MAX_PROFILE_BYTES // 2**20} MiB")
        lines = raw.decode("utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise fail(f"{path}: cannot read the torque profile: {exc}") from None
    rows: list[list[float]] = []
    for n, line in enumerate(lines, 1):
        text = line.split("#", 1)[0].strip()
        if not text:
            continue
        parts = [p.strip() for p in text.split(",")]
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            if not rows and n == 1:
                continue  # header
            raise fail(f"{path}:{n}: expected numbers t,T1,T2,T3, got {line.strip()!r}") from None
        if len(vals) != 4 or not all(abs(v) < float("inf") for v in vals):
            raise fail(f"{path}:{n}: expected 4 finite numbers t,T1,T2,T3, got {len(vals)}")
        if rows and vals[0] <= rows[-1][0]:
            raise fail(f"{path}:{n}: times must increase strictly ({vals[0]} after {rows[-1][0]})")
        rows.append(vals)
    if not rows:
        raise fail(f"{path}: the torque profile has no rows")
    a = np.array(rows)
    return a[:, 0], a[:, 1:]


def simulate(
    spec: str = SPEC_ARGUMENT,
    from_: Optional[str] = typer.Option(None, "--from", metavar="I|X,Y,PHI",
                                        help="Start: equilibrium index (of the `equilibria` result) or pose X,Y,PHI "
                                        "(m, m, rad), as in `control`."),
    velocity: str = typer.Option("0,0,0", metavar="VX,VY,OMEGA",
                                 help="Initial platform-frame origin velocity (m/s) and phi rate (rad/s)."),
    torque: str = typer.Option("0,0,0", metavar="T1,T2,T3", help="Constant torques at the base joints A1..A3 (N m)."),
    torque_profile: Optional[Path] = typer.Option(None, "--torque-profile", dir_okay=False, metavar="CSV",
                                                  help="CSV of t,T1,T2,T3 rows (s, N m), linearly interpolated "
                                                  "and held outside its span; replaces --torque."),
    duration: float = typer.Option(5.0, min=DURATION_RANGE[0], max=DURATION_RANGE[1], help="Simulated time (s)."),
    samples: int = SAMPLES_OPTION,
    rtol: Optional[float] = RTOL_OPTION,
    atol: Optional[float] = ATOL_OPTION,
    tol: float = typer.Option(1e-8, min=0.0, help="--check threshold on the relative energy-balance drift."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the energy balance drifts by more than --tol (relative)."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:  # fmt: skip
    """Integrate the free or actuated motion of a spring-3rpr platform (SI units, rad)."""
    from mechsyn.dynamics.simulate import simulate as run
    from mechsyn.dynamics.simulate import tolerances

    s = _spring_spec(spec)
    if from_ is None:
        raise fail("give the start with --from I (an equilibrium index) or --from X,Y,PHI (a pose)")
    model = _model(s)
    q0 = _pose_of(from_, _equilibria(s, model) if "," not in from_ else [], "--from")
    qd0, tau = numbers(velocity, 3, "--velocity"), numbers(torque, 3, "--torque")
    _tolerances(rtol, atol)
    check_out(out, force)
    profile = _read_profile(torque_profile) if torque_profile is not None else None
    with progress_bar("simulating") as advance:
        result = analyse(
            lambda: run(
                model, q0, qd0, duration, tau, *tolerances(s, rtol, atol), samples, progress=advance, profile=profile
            ),
            spec,
        )
    if "," not in from_:
        result = replace(result, start=replace(result.start, equilibrium=int(from_)))

    def files():
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import simulation_report

        import numpy as np

        u = np.asarray(result.u)
        active = [f"A{i + 1}" for i in range(3) if np.any(u[:, i] != 0)]
        title = "Actuated motion" if active else "Free motion"
        f = {
            "result.json": dumps(result),
            "motion.png": figures.time_series_figure(result, title),
            "path.png": figures.platform_path_figure(model, result.q),
            "motion.gif": figures.motion_animation(
                model, result.t, result.q, u, active, f"{title} of {result.mechanism}"
            ),
        }
        f["report.md"] = simulation_report(result, list(CAPTIONS["simulate"].items()))
        return f

    write_out(out, files, force)

    def table():
        from mechsyn.report.tables import simulation_table

        return simulation_table(result)

    emit(fmt, result, table)
    if check and not result.energy_drift <= tol:
        raise check_failed(
            "energy balance (E - E0 - work, relative to the energy scale)",
            f"drift {result.energy_drift:.3e}",
            f"--tol {tol:g}",
        )


def _tolerances(rtol: float | None, atol: float | None) -> None:
    """Integrator tolerances: finite, in (0, 1]; rtol at least 1e-14 (below that DOP853 cannot step)."""
    for name, v, lo in (("--rtol", rtol, 1e-14), ("--atol", atol, 1e-300)):
        if v is not None and not lo <= v <= 1.0:
            raise fail(f"{name} must be a number in [{lo:g}, 1] (got {v:g})")


def _npz_writer(lin: LinearisedModels):
    """A writer of the linearised models as .npz: arrays A_<id>, B_<id>, C_<id>, D_<id> per stable equilibrium
    (`np.load(path)["A_0"]`), so `control.ss(*(z[f"{k}_0"] for k in "ABCD"))` builds the plant."""

    def write(path) -> None:
        from mechsyn.report.output import write_npz

        import numpy as np

        write_npz(path, {f"{k}_{m.equilibrium}": np.asarray(getattr(m, k), float) for m in lin.models for k in "ABCD"})

    return write


def control(
    spec: str = SPEC_ARGUMENT,
    from_: str = typer.Option(..., "--from", metavar="I|X,Y,PHI",
                              help="Start: equilibrium index (of the `equilibria` result) or pose X,Y,PHI (m, m, rad)."),
    to: str = typer.Option(..., metavar="J|X,Y,PHI", help="Target: equilibrium index or pose X,Y,PHI (m, m, rad)."),
    actuators: str = typer.Option("A1,A2,A3", metavar="A1[,A2,A3]", help="Actuated base joints, e.g. A1 or A1,A3."),
    duration: float = typer.Option(2.0, min=DURATION_RANGE[0], max=DURATION_RANGE[1], help="Duration T of the reference motion (s)."),
    settle: Optional[float] = typer.Option(None, min=0.0, max=1e6, help="Time simulated after T (s); default T."),
    outputs: Optional[str] = typer.Option(None, metavar="pose|com|origin|theta",
                                          help="Controlled outputs: pose (3 actuators), com or origin (2), "
                                          "theta (the actuated legs' angles; default for 1)."),
    bandwidth: Optional[float] = typer.Option(None, min=1e-6, max=1e6,
                                              help="Closed-loop natural frequency (rad/s); default 8/T."),
    rtol: Optional[float] = RTOL_OPTION,
    atol: Optional[float] = ATOL_OPTION,
    samples: int = SAMPLES_OPTION,
    tol: float = typer.Option(1e-6, min=0.0, help="--check threshold on the final position (m) and angle (rad) errors."),
    check: bool = typer.Option(False, "--check", help="Exit 1 when the target is missed by more than --tol."),
    fmt: Format = FORMAT_OPTION,
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:  # fmt: skip
    """Computed-torque control between equilibria with 1, 2 or 3 base actuators, plus the linearised
    controllability of every stable equilibrium for every actuator set."""
    from mechsyn.dynamics.control import control as run
    from mechsyn.dynamics.control import controllability_table
    from mechsyn.dynamics.simulate import tolerances

    s = _spring_spec(spec)
    names = [a.strip().upper() for a in actuators.split(",") if a.strip()]
    if not names or any(n not in ("A1", "A2", "A3") for n in names) or len(set(names)) != len(names):
        raise fail(f"--actuators takes distinct names among A1, A2, A3, got {actuators!r}")
    legs = [int(n[1]) - 1 for n in names]
    _tolerances(rtol, atol)
    check_out(out, force)
    model = _model(s)
    eqs = _equilibria(s, model)
    q0, q1 = _pose_of(from_, eqs, "--from"), _pose_of(to, eqs, "--to")
    _require_stable_target(to, q1, eqs)

    stable = [(i, e.pose.array) for i, e in enumerate(eqs) if e.stable]
    table_c = analyse(lambda: controllability_table(model, stable), spec)
    with progress_bar("controlling") as advance:
        result = analyse(
            lambda: run(
                model,
                q0,
                q1,
                legs,
                duration,
                settle,
                outputs,
                bandwidth,
                *tolerances(s, rtol, atol),
                samples,
                table_c,
                progress=advance,
            ),
            spec,
        )
    result = replace(result, start_label=from_, target_label=to)

    def files():
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import control_report

        f = {
            "result.json": dumps(result),
            "angles.png": figures.control_angles_figure(model, result),
            "path.png": figures.platform_path_figure(model, result.q, result.target),
            "motion.gif": figures.motion_animation(
                model,
                result.t,
                result.q,
                result.u,
                list(result.actuators),
                f"Computed-torque control of {result.mechanism} with {', '.join(result.actuators)}",
                target=result.target,
            ),
        }
        from mechsyn.dynamics.control import linearised_models

        lin = linearised_models(model, stable, legs)
        f["linearised.json"] = dumps(lin)
        f["linearised.npz"] = _npz_writer(lin)
        f["report.md"] = control_report(result, list(CAPTIONS["control"].items()))
        return f

    warn_all(result.warnings)
    write_out(out, files, force)

    def table():
        from mechsyn.report.tables import control_table

        return control_table(result)

    emit(fmt, result, table)
    err = result.final_error
    if check and not (err.position <= tol and err.angle <= tol):
        from mechsyn.report.numbers import ang, angle_unit

        what, value = (
            ("position (COM)", f"{err.position:.3e} m")
            if not err.position <= tol
            else ("angle (phi)", f"{ang(err.angle, '.3e')} {angle_unit()}")
        )
        raise check_failed(f"final {what} error at the target", value, f"--tol {tol:g}")
