"""`mechsyn export` (MuJoCo MJCF) and `mechsyn check-mujoco` (MuJoCo's second opinion)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORMAT_OPTION, SPEC_ARGUMENT, Format, analyse, check_failed, emit, fail, load, say
from mechsyn.limits import MASS_RANGE
from mechsyn.vocabulary import Base, Design, ExportFormat
from mechsyn.vocabulary import BalanceMethod as CheckDesign


DESIGN_HELP = (
    "3rrr: original (no balancing), counterrotation (parallelograms and rotors) or trajectory "
    "(parallelograms only); ignored for spring-3rpr."
)


def _write(files: list[tuple[Path, str]], spec: str) -> None:
    """Write the exported files as one unit (`mechsyn.report.output.write_files`), never over the spec."""
    from mechsyn.report.output import OutputError, write_files

    inputs = [] if spec == "-" else [Path(spec)]
    try:
        write_files(files, inputs)
    except OutputError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(
            f"cannot write {', '.join(str(p) for p, _ in files)}: {exc.strerror or exc}; nothing was written"
        ) from None


def export(
    spec: str = SPEC_ARGUMENT,
    fmt: ExportFormat = typer.Option(ExportFormat.mjcf, "--format", "-f", help="mjcf: a MuJoCo model (XML)."),
    design: Design = typer.Option(Design.counterrotation, help=DESIGN_HELP),
    base: Base = typer.Option(Base.fixed, help="fixed: the base is the world; free: a free-floating base body (zero "
                              "gravity), so the model shows what shaking does to it."),
    base_mass: Optional[float] = typer.Option(None, min=MASS_RANGE[0], max=MASS_RANGE[1], show_default=False,
                                              help="With --base free: the base's mass (kg); default 10 times the "
                                              "moving mass."),
    out: Path = typer.Option(..., "--out", "-o", dir_okay=False, show_default=False, help="The MJCF file to write."),
    trajectory: Optional[Path] = typer.Option(None, "--trajectory", dir_okay=False, show_default=False,
                                              help="3rrr: also write the motion's joint angles as CSV (t in s, "
                                              "theta1..theta3 in rad: the servo targets)."),
) -> None:  # fmt: skip
    """Export a design to MuJoCo (MJCF): the mechanism, its balancing bodies, springs, servos or motors.
    SI units; angles in rad; the mechanism in the x-y plane, hinges about z."""
    from mechsyn.schema.models import SpringRPR, ThreeRRR

    s = load(spec)
    mech = s.mechanism
    if not isinstance(mech, (SpringRPR, ThreeRRR)):
        raise fail(
            f"{spec}: mechanism.type: export needs spring-3rpr or 3rrr (got {mech.type}: a general linkage "
            "has no dynamics to export)"
        )
    if base_mass is not None and base is not Base.free:
        raise fail("--base-mass needs --base free")
    csv: str | None = None
    planned = None
    if isinstance(mech, SpringRPR):
        if trajectory is not None:
            raise fail("--trajectory is for a 3rrr (the spring platform has no planned motion)")
        from mechsyn.export.mjcf import spring_rpr

        if base is Base.free:
            raise fail("--base free is for a 3rrr (the spring platform's anchors are the world)")
        exported = analyse(lambda: spring_rpr(s), spec)
    else:
        from mechsyn.balance.counterrotation import inputs
        from mechsyn.export.mjcf import three_rrr
        from mechsyn.export.trajectory import feedforward, joint_csv

        model, settings = analyse(lambda: inputs(s, None), spec)
        if trajectory is not None:
            ff = analyse(lambda: feedforward(model, settings, design.value), spec)
            csv = joint_csv(ff)
            planned = (ff.t, ff.q)
        exported = analyse(
            lambda: three_rrr(model, design.value, base.value, base_mass, planned, settings=settings), spec
        )
    _write([(out, exported.xml)] + ([(trajectory, csv)] if trajectory is not None and csv is not None else []), spec)
    say(
        "",
        "",
        f"wrote {out} ({len(exported.joints)} joints, actuators {', '.join(exported.actuated)}; open it "
        f"with: python -m mujoco.viewer --mjcf={out})",
    )
    if csv is not None:
        say("", "", f"wrote {trajectory}")


def check_mujoco(
    spec: str = SPEC_ARGUMENT,
    design: CheckDesign = typer.Option(CheckDesign.counterrotation, help="3rrr: the balanced design to check against "
                                       "the original."),
    base_mass: Optional[float] = typer.Option(None, min=MASS_RANGE[0], max=MASS_RANGE[1], show_default=False,
                                              help="3rrr: the free base's mass (kg); default 10 times the moving mass."),
    check: bool = typer.Option(False, "--check", help="Exit 1 unless MuJoCo agrees: 3rrr, the free base moves at most "
                               "1e-4 of the original's with the balanced design (both time steps); spring-3rpr, every stable equilibrium settles "
                               "and every saddle is left."),
    fmt: Format = FORMAT_OPTION,
) -> None:  # fmt: skip
    """Run the exported model in MuJoCo: a balanced 3rrr on a free base against the original, or a damped
    spring platform from near each equilibrium. Needs the extra: pip install 'mechsyn[mujoco]'."""
    from mechsyn.schema.models import SpringRPR, ThreeRRR

    s = load(spec)
    mech = s.mechanism
    if not isinstance(mech, (SpringRPR, ThreeRRR)):
        raise fail(f"{spec}: mechanism.type: check-mujoco needs spring-3rpr or 3rrr (got {mech.type})")
    from mechsyn.export import mujoco_check
    from mechsyn.report.tables import mujoco_table

    if isinstance(mech, ThreeRRR):
        rrr = analyse(lambda: mujoco_check.check_three_rrr(s, design.value, base_mass), spec)
        emit(fmt, rrr, lambda: mujoco_table(rrr))
        if check and not rrr.check.passed:
            raise check_failed(f"MuJoCo: {rrr.check.what}", f"{rrr.check.ratio:.3e}", f"{rrr.check.limit:g}")
    else:
        springs = analyse(lambda: mujoco_check.check_spring(s), spec)
        emit(fmt, springs, lambda: mujoco_table(springs))
        if check and springs.unconfirmed:
            raise check_failed(
                "MuJoCo: equilibria not confirmed (a stable one did not settle, or a saddle was not left)",
                ", ".join(map(str, springs.unconfirmed)),
                "none",
            )
