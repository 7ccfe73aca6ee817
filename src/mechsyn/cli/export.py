"""`mechsyn export` (MuJoCo MJCF) and `mechsyn check-mujoco` (MuJoCo's second opinion)."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORMAT_OPTION, SPEC_ARGUMENT, Format, check_failed, emit, fail, guard, load, say
from mechsyn.limits import MASS_RANGE


class ExportFormat(str, enum.Enum):
    mjcf = "mjcf"


class Design(str, enum.Enum):
    original = "original"
    counterrotation = "counterrotation"
    trajectory = "trajectory"


class CheckDesign(str, enum.Enum):
    """The balanced designs check-mujoco compares with the original."""

    counterrotation = "counterrotation"
    trajectory = "trajectory"


class Base(str, enum.Enum):
    fixed = "fixed"
    free = "free"


DESIGN_HELP = ("3rrr: original (no balancing), counterrotation (parallelograms and rotors) or trajectory "
               "(parallelograms only); ignored for spring-3rpr.")


def _write(files: list[tuple[Path, str]], spec: str) -> None:
    """Write the exported files as one unit (`mechsyn.report.output.write_files`), never over the spec."""
    from mechsyn.report.output import OutputError, write_files

    inputs = [] if spec == "-" else [Path(spec)]
    try:
        write_files(files, inputs)
    except OutputError as exc:
        raise fail(str(exc)) from None
    except OSError as exc:
        raise fail(f"cannot write {', '.join(str(p) for p, _ in files)}: {exc.strerror or exc}; nothing was written") from None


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
) -> None:
    """Export a design to MuJoCo (MJCF): the mechanism, its balancing bodies, springs, servos or motors.
    SI units; angles in rad; the mechanism in the x-y plane, hinges about z."""
    from mechsyn.schema.models import SpringRPR, ThreeRRR

    s = load(spec)
    mech = s.mechanism
    if not isinstance(mech, (SpringRPR, ThreeRRR)):
        raise fail(f"{spec}: mechanism.type: export needs spring-3rpr or 3rrr (got {mech.type}: a general linkage "
                   "has no dynamics to export)")
    if base_mass is not None and base is not Base.free:
        raise fail("--base-mass needs --base free")
    if isinstance(mech, SpringRPR):
        if trajectory is not None:
            raise fail("--trajectory is for a 3rrr (the spring platform has no planned motion)")
        from mechsyn.export.mjcf import spring_rpr

        if base is Base.free:
            raise fail("--base free is for a 3rrr (the spring platform's anchors are the world)")
        exported = guard(lambda: spring_rpr(s).__dict__, spec)
    else:
        from mechsyn.export.mjcf import three_rrr

        exported = guard(lambda: three_rrr(s, design.value, base.value, base_mass).__dict__, spec)
    csv = None
    if trajectory is not None:
        from mechsyn.export.trajectory import joint_csv

        csv = guard(lambda: joint_csv(s, design.value), spec)
    _write([(out, exported["xml"])] + ([(trajectory, csv)] if trajectory is not None and csv is not None else []), spec)
    say("", "", f"wrote {out} ({len(exported['joints'])} joints, actuators {', '.join(exported['actuated'])}; open it "
        f"with: python -m mujoco.viewer --mjcf={out})")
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
) -> None:
    """Run the exported model in MuJoCo: a balanced 3rrr on a free base against the original, or a damped
    spring platform from near each equilibrium. Needs the extra: pip install 'mechsyn[mujoco]'."""
    from mechsyn.schema.models import SpringRPR, ThreeRRR

    s = load(spec)
    mech = s.mechanism
    if not isinstance(mech, (SpringRPR, ThreeRRR)):
        raise fail(f"{spec}: mechanism.type: check-mujoco needs spring-3rpr or 3rrr (got {mech.type})")
    from mechsyn.export import mujoco_check

    if isinstance(mech, ThreeRRR):
        result = guard(lambda: mujoco_check.check_three_rrr(s, design.value, base_mass), spec)
    else:
        result = guard(lambda: mujoco_check.check_spring(s), spec)
    emit(fmt, result, lambda: _table(result))
    if check:
        if "equilibria" in result:
            bad = [r["index"] for r in result["equilibria"] if not r["settled"]]
            if bad:
                raise check_failed("MuJoCo: equilibria not confirmed (a stable one did not settle, or a saddle was not "
                                   "left)", ", ".join(map(str, bad)), "none")
        else:
            c = result["check"]
            if not c["passed"]:
                raise check_failed(f"MuJoCo: {c['what']}", f"{c['ratio']:.3e}", f"{c['limit']:g}")


def _table(result: dict):
    from rich.table import Table

    from mechsyn.report.numbers import num

    if "equilibria" in result:
        t = Table(title=f"MuJoCo check of {result['mechanism']}: damped runs from near each equilibrium")
        for col in ("equilibrium", "stable", "confirmed", "distance (m)", "time (s)", "half step: distance (m)"):
            t.add_column(col, justify="right")
        for r, h in zip(result["equilibria"], result["refined"]["equilibria"]):
            t.add_row(str(r["index"]), "yes" if r["stable"] else "saddle",
                      ("settled" if r["stable"] else "left") if r["settled"] else "NO", num(r["distance"], ".3e"),
                      num(r["time"], ".4g"), num(h["distance"], ".3e"))
        return t
    t = Table(title=f"MuJoCo check of {result['mechanism']} ({result['design']}) on a free base, zero gravity")
    from mechsyn.report.numbers import ang, angle_unit

    for col in ("", "max base displacement (m)", f"max base rotation ({angle_unit()})"):
        t.add_column(col, justify="right")
    for key in ("original", "balanced"):
        t.add_row(key, num(result[key]["max_base_displacement"], ".3e"), ang(result[key]["max_base_rotation"], ".3e"))
    t.add_row("ratio", num(result["displacement_ratio"], ".3e"), num(result["rotation_ratio"], ".3e"))
    ref = result["refined"]
    t.add_row("ratio, half step", num(ref["displacement_ratio"], ".3e"), num(ref["rotation_ratio"], ".3e"))
    c = result["check"]
    t.caption = (f"check {'passed' if c['passed'] else 'FAILED'}: worst ratio {num(c['ratio'], '.3e')} (limit "
                 f"{c['limit']:g}); servo tracking error {num(result['tracking_error'], '.2e')} rad; loop violation "
                 f"{num(result['loop_violation'], '.2e')} m; time step {result['settings']['timestep']:g} s, "
                 f"{result['settings']['integrator']}, MuJoCo {result['settings']['mujoco']}")
    return t
