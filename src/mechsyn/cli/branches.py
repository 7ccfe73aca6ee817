"""`mechsyn branches`: equilibrium branches under a base torque or a spec value, with folds and branch points."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import typer

if TYPE_CHECKING:
    from mechsyn.statics.payload import Capacity

from mechsyn.cli.common import (FORCE_OPTION, OUT_OPTION, SPEC_ARGUMENT, TABLE_FORMAT_OPTION, TableFormat, check_out, emit,
                                analyse, fail, load, progress_bar, write_out)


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
) -> None:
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
    from mechsyn.statics.branches import branches as run

    def work():
        with progress_bar("branches") as advance:
            result = run(s, actuator, parameter, rng, progress=advance)
        if parameter is not None or switching == "none":
            return result
        from mechsyn.dynamics.switching import attach, switching as table

        with progress_bar("switching") as advance:
            return attach(result, table(s, ["A1", "A2", "A3"] if switching == "all" else [actuator],
                                        rng, progress=advance))

    typed = analyse(work, spec)
    from mechsyn.report.jsonify import plain

    result = plain(typed)

    def files():
        from mechsyn.report import figures
        from mechsyn.report.jsonify import dumps
        from mechsyn.report.markdown import branches_report

        from mechsyn.report.tables_csv import branch_points_csv, events_csv, switching_csv

        caps = [("branches.png", "Bifurcation diagram: the parameter against the platform's x and y")]
        out_files = {"result.json": dumps(result), "branches.png": figures.bifurcation_figure(result),
                     "events.csv": events_csv(result), "branches.csv": branch_points_csv(result)}
        if result.get("switching") is not None:
            caps.append(("switching.png", "Switching graph: which stable state one actuator takes to which"))
            out_files["switching.png"] = figures.switching_figure(result)
            out_files["switching.csv"] = switching_csv(result)
        out_files["report.md"] = branches_report(result, caps, typed.capacity)
        return out_files

    if result["search"].get("stopped_by"):
        from mechsyn.cli.common import warn

        warn(f"incomplete: {result['search']['stopped_by']} (narrow --range)")
    write_out(out, files, force)

    def csv():
        from mechsyn.report.tables_csv import events_csv, switching_csv

        return switching_csv(result) if csv_table == "switching" else events_csv(result)

    emit(fmt, result, lambda: _table(result, typed.capacity), csv)


def _table(result: dict, capacity: list[Capacity] | None):
    from rich.console import Group
    from rich.table import Table
    from rich.text import Text

    import math

    from mechsyn.report.numbers import angle_unit, column, num
    from mechsyn.report.tables import user

    par = result["parameter"]
    t = Table(title=f"{user(result['mechanism'])}: folds and branch points under {par['name']} "
                    f"[{num(par['range'][0], '.4g')}, {num(par['range'][1], '.4g')}] {par['unit']}")
    for col in ("event", f"parameter ({par['unit']})", "x (m)", "y (m)", f"phi ({angle_unit()})", "branch"):
        t.add_column(col, justify="right")
    events = sorted(result["events"], key=lambda e: e["parameter"])
    # one format per column: 6 significant digits for the column's largest value, the same decimals in every row
    deg = angle_unit() == "deg"
    cols = [column([e["parameter"] for e in events], 6)] + [column([e["pose"][k] for e in events], 6) for k in ("x", "y")]
    cols.append(column([math.degrees(e["pose"]["phi"]) if deg else e["pose"]["phi"] for e in events], 6))
    for n, e in enumerate(events):
        t.add_row(e["kind"], *(c[n] for c in cols), ",".join(str(b) for b in e["branches"]))
    pts = sum(len(b["points"]) for b in result["branches"])
    parts: list[Any] = [t, Text(f"{len(result['branches'])} branches ({pts} points) from {result['search']['starts']} "
                     "equilibria at the spec's value")]
    if capacity:
        from mechsyn.report.tables import capacity_table

        pt = par.get("point", [0.0, 0.0])
        parts.append(capacity_table(capacity, f"Payload capacity: how much {user(par['name'])} at "
                                    f"({num(pt[0], '.4g')}, {num(pt[1], '.4g')}) m may change each way before each "
                                    "stable state gives way"))
    if result.get("switching") is not None:
        s = Table(title="Switching: hold just past the fold torque, then release")
        for col in ("actuator", "from", "fold torque (N m)", "event", "under the torque", "rests in after release"):
            s.add_column(col, justify="right")
        for r in result["switching"]:
            under = ("-" if r["outcome"] != "rests" else
                     f"rests (branch of {r['lands_in']['branch_of']})" if r["lands_in"]["branch_of"] is not None
                     else "rests")
            s.add_row(r["actuator"], str(r["from"]), num(r["fold_torque"], "+.6g") if r["fold_torque"] is not None else
                      f"none {r['sign']}", r["event"] or "-", under if r["outcome"] != "turns" else "turns about its joint",
                      "-" if r["after_release"] is None else str(r["after_release"]))
        d = result["switching_setup"]["damping"]
        parts += [s, Text(f"damping {', '.join(num(c, '.4g') for c in d['values'])} N s/m ({d['source']})")]
    return Group(*parts)
