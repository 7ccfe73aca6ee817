"""`mechsyn branches`: equilibrium branches under a base torque or a spec value, with folds and branch points."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from mechsyn.cli.common import FORCE_OPTION, OUT_OPTION, SPEC_ARGUMENT, TABLE_FORMAT_OPTION, TableFormat, check_out
from mechsyn.cli.common import emit, analyse, fail, load, progress_bar, write_out


def _range(text: Optional[str]) -> Optional[tuple[float, float]]:
    import math

    if text is None:
        return None
    parts = text.split(":")
    try:
        lo, hi = (float(parts[0]), float(parts[1])) if len(parts) == 2 else (math.nan, math.nan)
    except ValueError:
        lo = hi = math.nan
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise fail(f"--range {text!r}: give LO:HI (numbers)")
    if not lo < hi:
        raise fail(f"--range {text!r}: LO must be below HI (an empty range)")
    return lo, hi


def branches(
    spec: str = SPEC_ARGUMENT,
    actuator: Optional[str] = typer.Option(None, metavar="A1|A2|A3", show_default=False,
                                           help="The parameter is a constant torque at this base joint (N m, "
                                           "counter-clockwise on the leg)."),
    parameter: Optional[str] = typer.Option(None, metavar="FIELD", show_default=False,
                                            help="The parameter is this spec value instead: "
                                            "mechanism.springs.stiffness / .free_length (springs[i] when listed), "
                                            "mechanism.base.anchors[i][c], mechanism.platform.anchors[i][c], "
                                            "mechanism.loads.force[c] (N, at the load's point) or .gravity[c] "
                                            "(m/s^2), each with a capacity table, or mechanism.loads.moment (N m)."),
    value_range: Optional[str] = typer.Option(None, "--range", metavar="LO:HI", show_default=False,
                                              help="Range of the parameter, containing its spec value (torque or "
                                              "moment: default +-k l^2/4; a force: +-k l/4; a length or stiffness: "
                                              "0.5 to 1.5 times it; a coordinate: +-l/4; l the frame length)."),
    switching: str = typer.Option("this", "--switching", metavar="this|all|none",
                                  help="With --actuator: the switching table (fold torque of every stable state "
                                  "each way, where the platform lands and rests after the release, by damped "
                                  "simulation) for this actuator, for all three, or none."),
    fmt: TableFormat = TABLE_FORMAT_OPTION,
    csv_table: str = typer.Option("events", "--csv-table", metavar="events|switching",
                                  help="With --format csv: the folds and branch points, or the switching table. "
                                  "--out writes both as events.csv and switching.csv, and every branch point as "
                                  "branches.csv."),
    out: Optional[Path] = OUT_OPTION,
    force: bool = FORCE_OPTION,
) -> None:  # fmt: skip
    """Equilibrium branches of a spring-3rpr by pseudo-arclength continuation in a base torque or a spec value,
    with folds (LP) and branch points (BP) located to round-off. SI units; angles in rad."""
    if (actuator is None) == (parameter is None):
        raise fail("give exactly one of --actuator A1|A2|A3 and --parameter FIELD")
    if switching not in ("this", "all", "none"):
        raise fail(f"--switching {switching}: one of this, all, none")
    if csv_table not in ("events", "switching"):
        raise fail(f"--csv-table {csv_table}: one of events, switching")
    if csv_table == "switching" and (parameter is not None or switching == "none"):
        raise fail("--csv-table switching needs --actuator and a switching table (--switching this or all)")
    s = load(spec)
    rng = _range(value_range)
    check_out(out, force)
    from mechsyn.dynamics.switching import spring_model
    from mechsyn.statics.branches import BranchSettings, parameter_of
    from mechsyn.statics.branches import branches as run

    model, settings = analyse(lambda: spring_model(s, None, "branches"), spec)

    def work():
        par = parameter_of(s, model, actuator, parameter)
        with progress_bar("branches") as advance:
            result = run(model, par, BranchSettings(rng, settings.search), progress=advance)
        if parameter is not None or switching == "none":
            return result
        from mechsyn.dynamics.switching import attach, switching as table

        actuators = ["A1", "A2", "A3"] if switching == "all" else [actuator]
        with progress_bar("switching") as advance:
            return attach(result, table(model, actuators, rng, progress=advance, settings=settings))

    typed = analyse(work, spec)

    def files():
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import branches_report

        from mechsyn.report.tables_csv import branch_points_csv, events_csv, switching_csv

        caps = [("branches.png", "Bifurcation diagram: the parameter against the platform's x and y")]
        out_files = {
            "result.json": dumps(typed),
            "branches.png": figures.bifurcation_figure(typed),
            "events.csv": events_csv(typed),
            "branches.csv": branch_points_csv(typed),
        }
        if typed.switching is not None:
            caps.append(("switching.png", "Switching graph: which stable state one actuator takes to which"))
            out_files["switching.png"] = figures.switching_figure(typed)
            out_files["switching.csv"] = switching_csv(typed)
        out_files["report.md"] = branches_report(typed, caps)
        return out_files

    if typed.search.stopped_by:
        from mechsyn.cli.common import warn

        warn(f"incomplete: {typed.search.stopped_by} (narrow --range)")
    write_out(out, files, force)

    def csv():
        from mechsyn.report.tables_csv import events_csv, switching_csv

        return switching_csv(typed) if csv_table == "switching" else events_csv(typed)

    def table():
        from mechsyn.report.tables import branches_table

        return branches_table(typed)

    emit(fmt, typed, table, csv)
