"""rich renderings of plain-data results (the CLI prints them; nothing here prints)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from mechsyn.report.numbers import ang, angle_unit, column, num
from mechsyn.report.text import clean

from rich.markup import escape
from rich.table import Table
from rich.text import Text

if TYPE_CHECKING:  # the result types, for annotations: importing them would slow every command's start
    from mechsyn.report.grid import Cell, Grid
    from mechsyn.export.mujoco_check import FreeBaseCheck, SpringCheck
    from mechsyn.mobility import MobilityResult
    from mechsyn.model.summary import Summary
    from mechsyn.balance.counterrotation import CounterRotationResult
    from mechsyn.balance.trajectory import TrajectoryResult
    from mechsyn.dynamics.control import ControlResult
    from mechsyn.dynamics.simulate import SimulationResult
    from mechsyn.dynamics.transfer import TransferResult
    from mechsyn.statics.branches import BranchesResult
    from mechsyn.statics.equilibria import EquilibriaResult
    from mechsyn.statics.payload import Capacity
    from mechsyn.synthesis.stable_states import SynthesisResult


def capacity_cell(c: Capacity) -> str:
    """A capacity (its `unit`) as text: the number, "> searched" when the state carries the whole range, or "?"
    when its branch ended first (the reason is in `ends`)."""
    if c.capacity is not None:
        return num(c.capacity, ".6g")
    return "?" if c.ends else f"> {num(c.searched, '.4g')}"


def capacity_table(rows: list[Capacity], title: str) -> Table:
    """The payload capacities (`mechsyn.statics.payload.Capacity` rows) of `equilibria --payload` and of
    `branches --parameter mechanism.loads.force[c]`."""
    from rich import box

    t = Table(title=title, box=box.SIMPLE_HEAD)
    unit = rows[0].unit if rows else "N"
    for col in (
        "stable state",
        "force along" if unit == "N" else "gravity along",
        f"capacity ({unit})",
        "event",
        "gives way at x, y (m)",
        "comes to rest at x, y (m)",
        f"phi ({angle_unit()})",
    ):
        t.add_column(col, justify="right")
    for c in rows:
        d = c.direction
        way = f"({num(d[0], '.3g')}, {num(d[1], '.3g')})"
        fold, snap = c.fold_pose, c.snaps_to
        t.add_row(
            str(c.state),
            way,
            capacity_cell(c),
            c.event or "-",
            "-" if fold is None else f"{num(fold[0], '.4f')}, {num(fold[1], '.4f')}",
            "-" if snap is None else f"{num(snap[0], '.4f')}, {num(snap[1], '.4f')}",
            "-" if snap is None else ang(snap[2], ".4f"),
        )
    return t


def user(text: Any) -> str:
    """User-supplied text (names, paths) made safe for a rich renderable: control characters (ANSI
    escapes, bells...) removed and rich markup escaped. JSON keeps the text exact."""
    return escape(clean(text, newlines=True))


def fmt(v: Any, digits: int = 6) -> str:
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(fmt(x, digits) for x in v) + ")"
    return str(v)


# units of the summary's leaf fields (SI; angles in rad)
UNITS = {
    "stiffness": "N/m",
    "free_length": "m",
    "damping": "N s/m",
    "length": "m",
    "mass": "kg",
    "com": "m",
    "inertia": "kg m^2",
    "home_reach_margin": "m",
    "x": "m",
    "y": "m",
    "phi": "rad",
    "force": "N",
    "point": "m",
    "moment": "N m",
    "gravity": "m/s^2",
}


def _flat(prefix: str, value: Any) -> list[str]:
    """key=value strings of a nested mapping, numbers formatted, each with its unit."""
    if isinstance(value, dict):
        out: list[str] = []
        for k, v in value.items():
            out += _flat(f"{prefix}.{k}" if prefix else str(k), v)
        return out
    leaf = prefix.rsplit(".", 1)[-1]
    unit = UNITS.get(leaf)
    if unit == "rad" and isinstance(value, (int, float)):
        return [f"{prefix}={ang(value, 'g')} {angle_unit()}"]
    return [f"{prefix}={fmt(_tolist(value))}" + (f" {unit}" if unit else "")]


def summary_table(summary: Summary) -> Table:
    """Every field of a spec's summary, nested records flattened (`mechsyn validate`)."""
    from mechsyn.report.jsonify import plain

    t = Table(title=f"{user(summary.name)} ({summary.type})", show_header=True)
    t.add_column("field")
    t.add_column(f"value (SI units, {angle_unit()})")
    for key, value in plain(summary).items():
        if key in ("name", "type") or value is None:
            continue
        if key in ("springs", "legs"):
            for i, item in enumerate(value):
                t.add_row(f"{key}[{i}]", "\n".join(_flat("", item)))
        elif isinstance(value, dict):
            t.add_row(key, "\n".join(_flat("", value)))
        else:
            t.add_row(key, user(fmt(_tolist(value))))
    return t


def _tolist(v: Any) -> Any:
    return v.tolist() if hasattr(v, "tolist") else v


JOINT_LETTER = {"revolute": "R", "prismatic": "P", "spring-prismatic": "S", "gear": "G"}


def mobility_grid(results: list[MobilityResult]) -> Grid:
    """The mobility table of `mechsyn dof` (one row per spec), with the diagnosis of every spec whose counts
    disagree as its notes."""
    from mechsyn.report.grid import Flag, Grid

    rows: list[list[Cell]] = [
        [
            r.mechanism,
            r.type,
            str(r.links),
            " ".join(f"{n}{JOINT_LETTER[k]}" for k, n in r.joints.items()),
            str(r.gruebler),
            str(r.numeric),
            Flag("yes" if r.agree else "no", r.agree),
            r.configuration,
        ]
        for r in results
    ]
    return Grid(
        title="Mobility: Gruebler-Kutzbach versus numeric rank",
        columns=["mechanism", "type", "links", "joints", "Gruebler", "numeric", "agree", "configuration"],
        rows=rows,
        caption="joints: R revolute, P prismatic, S spring-prismatic, G gear pair",
        notes=[f"{r.mechanism}: {r.diagnosis}" for r in results if not r.agree],
    )


def mobility_table(results: list[MobilityResult]):
    """The mobility table, then the diagnosis of every spec whose counts disagree."""
    from rich.console import Group

    grid = mobility_grid(results)
    return Group(grid.rich(), *[Text(clean(n, newlines=True)) for n in grid.notes])


def equilibria_table(result: EquilibriaResult):
    """Equilibria as a rich table, then the singular configurations and the search facts."""
    from rich.console import Group
    from rich.text import Text

    from rich import box

    t = Table(
        title=f"{user(result.mechanism)}: {len(result.equilibria)} equilibria ({result.method}), by energy",
        caption=f"pose of the platform frame (m, {angle_unit()}); spring forces F (N): + compressed, - tension; "
        "min eig: smallest eigenvalue of the dimensionless Hessian (V / (k_max l^2) over the platform "
        "centroid / l and phi), 3 significant digits; no (k): unstable with Morse index k; "
        "degenerate: a zero eigenvalue (relative 1e-9), no Morse index; id: what --from/--to take "
        "(with sqp: the complete set's id, new when it holds no such equilibrium); springs through platform: "
        "those (numbered 1..3 like A_i, B_i) that pass through the platform",
        box=box.SIMPLE_HEAD,
        padding=(0, 1),
        collapse_padding=True,
        show_edge=False,
    )
    for col in ("id", "x", "y", "phi", "V (J)", "F1", "F2", "F3", "min eig", "stable", "springs through platform"):
        t.add_column(col, justify="right", no_wrap=True)
    eqs = result.equilibria
    energy = column([e.energy for e in eqs])
    eig = [num(e.hessian_eigenvalues_normalized[0], ".3g") for e in eqs]  # per value: small margins stay visible
    for i, e in enumerate(eqs):
        p, f = e.pose, e.spring_forces
        crossing = e.springs_through_platform
        t.add_row(
            "new" if e.id is None else str(e.id),
            num(p.x, ".4f"),
            num(p.y, ".4f"),
            ang(p.phi, ".4f"),
            energy[i],
            num(f[0], "+.2f"),
            num(f[1], "+.2f"),
            num(f[2], "+.2f"),
            eig[i],
            "[yellow]degenerate[/]" if e.degenerate else "[green]yes[/]" if e.stable else f"[red]no[/] ({e.index})",
            f"[yellow]{', '.join(map(str, crossing))}[/]" if crossing else "",
        )
    parts: list[Any] = [t]
    if result.singular:
        s = Table(title="Singular configurations: a collapsed spring (l = 0) holding the others", box=box.SIMPLE_HEAD)
        for col in ("leg", "x (m)", "y (m)", f"phi ({angle_unit()})", "other force (N)", "capacity kL (N)"):
            s.add_column(col, justify="right")
        for c in result.singular:
            p = c.pose
            s.add_row(
                str(c.leg),
                f"{num(p.x, '.6f')}",
                f"{num(p.y, '.6f')}",
                f"{ang(p.phi, '.6f')}",
                f"{num(c.other_force, '.4g')}",
                f"{num(c.capacity, '.4g')}",
            )
        parts.append(s)
    if result.landscape:
        b = Table(
            title="Energy barriers: the lowest saddle above each stable state (steepest-descent paths)",
            box=box.SIMPLE_HEAD,
        )
        for col in ("stable state", "barrier (J)", "over saddle", "leads to", "path length (m)"):
            b.add_column(col, justify="right")
        for way in result.landscape.lowest:
            b.add_row(
                str(way.from_), num(way.barrier, ".4g"), str(way.saddle), str(way.to), num(way.path_length, ".4g")
            )
        parts.append(b)
    if result.payload:
        d = result.payload[0].direction
        parts.append(
            capacity_table(
                result.payload,
                "Payload capacity: the largest force at the COM along "
                f"({num(d[0], '.3g')}, {num(d[1], '.3g')}) each stable state carries",
            )
        )
    parts.append(Text(search_summary(result)))
    return Group(*parts)


def search_summary(result: EquilibriaResult) -> str:
    from mechsyn.statics.equilibria import Search

    s = result.search
    if not isinstance(s, Search):
        return (
            f"SQP: {s.starts} starts, {s.function_evaluations} function evaluations; found {s.found} of "
            f"the {s.complete_set_size} equilibria of the complete set, missed {len(s.missed)}, "
            f"spurious {s.spurious}."
        )
    if s.index_check is None:
        check = "not applicable: degenerate equilibria (a zero Hessian eigenvalue) have no Morse index"
    else:
        check = "balances" if s.index_check else "DOES NOT balance: the set may be incomplete"
    kept = f"{s.kept} of {s.found} equilibria inside the bounds. " if s.bounds else ""
    worst = max((e.residual for e in result.equilibria), default=0.0)
    cert = ""
    if s.non_isolated is not None:
        cert += (
            f" A continuous family of equilibria was found ({s.non_isolated.count} samples, in "
            "search.non_isolated); only isolated equilibria are listed."
        )
    c = s.certificate
    if c is not None:
        cover = ", polar boxes around a Cartesian core" if c.cover == "polar annulus" else ""
        cert += (
            f" Interval certificate: {'PROVEN complete' if c.certified else 'not proven'} "
            f"({c.boxes} boxes{cover}, {c.proven_unique} of {c.roots} roots proven unique"
            + (f", {c.added_by_certificate} added by the proof" if c.added_by_certificate else "")
            + (f", {c.unresolved_boxes} boxes unresolved" if c.unresolved_boxes else "")
            + (
                (
                    f"; the budget of {c.max_boxes:,} boxes ran out (--certify-boxes)"
                    if (c.stopped_by or "the box budget") == "the box budget"
                    else f"; stopped at {c.stopped_by}"
                )
                if c.exhausted
                else ""
            )
            + ")."
        )
    return (
        f"{kept}Largest |grad V| {num(worst, '.1e')}. Newton multistart: {s.starts} starts in {s.rounds} round(s), region |t - a0| <= "
        f"{num(s.region.radius, '.4g')} m around a0 = ({num(s.region.center[0], '.4g')}, {num(s.region.center[1], '.4g')}); "
        f"index sum {s.index_sum} vs singular-curve sum {s.singular_index_sum}: {check}.{cert}"
    )


def balance_table(result: CounterRotationResult | TrajectoryResult):
    from mechsyn.balance.cost import BalancingCost
    from mechsyn.balance.counterrotation import ShakingCheck
    from mechsyn.balance.trajectory import TrajectoryResult

    from rich import box
    from rich.console import Group
    from rich.text import Text

    rotors = all(leg.rotors for leg in result.legs)
    caption = "A, D, E: angular-momentum coefficients (kg m^2)" + (
        "; rotor a geared to the proximal link, rotor b to link 4 (kg m^2)" if rotors else ""
    )
    title = "reactionless design" if result.verdict.reactionless else "NOT reactionless"
    t = Table(
        title=f"{user(result.mechanism)}: {title} ({result.method})",
        box=box.SIMPLE_HEAD,
        padding=(0, 1),
        collapse_padding=True,
        show_edge=False,
        caption=caption,
    )
    cols = ["leg", "d1 (m)", "d2 (m)", "m1 (kg)", "m4 (kg)", "A", "D", "E"] + (["rotor a", "rotor b"] if rotors else [])
    for col in cols:
        t.add_column(col, justify="right", no_wrap=True)
    legs = result.legs
    coef = [leg.coefficients for leg in legs]
    scale = max(abs(c.A) + abs(c.D) for c in coef)
    A, D = column([c.A for c in coef]), column([c.D for c in coef])
    E = column([c.E for c in coef], tiny=1e-12 * scale)  # zero by design; round-off shown as 0
    ra = column([leg.rotors[0].inertia for leg in legs]) if rotors else []
    rb = column([leg.rotors[1].inertia for leg in legs]) if rotors else []
    for i, leg in enumerate(legs):
        row = [
            str(i + 1),
            num(leg.d1, ".4f"),
            num(leg.d2, ".4f"),
            num(leg.m1, ".4f"),
            num(leg.m4, ".4f"),
            A[i],
            D[i],
            E[i],
        ] + ([ra[i], rb[i]] if rotors else [])
        t.add_row(*row)
    v = result.verification
    pr = result.platform_replacement
    lines = [
        f"added mass {num(result.added_mass, '.4g')} kg"
        + (
            f", rotor inertia {num(result.cost.rotor_inertia, '.4g')} kg m^2 (reflected through the gears "
            f"{num(result.cost.reflected_rotor_inertia, '.4g')})"
            if rotors
            else " (no rotors)"
        ),
        f"platform replacement: {'satisfied' if pr.satisfied else 'NOT satisfied'} (inertia mismatch "
        f"{num(pr.inertia_mismatch, '.3g', tiny=1e-12 * abs(pr.inertia_platform))} kg m^2)",
    ]
    c = result.cost
    lines.append(
        f"cost: added mass {num(c.added_mass_ratio * 100, '.3g')} % of the moving mass, added inertia "
        f"{num(c.added_inertia_ratio, '.3g')} x the original's, peak torque {num(c.peak_torque, '.4g')} N m "
        f"({num(c.torque_ratio, '.3g')} x the original's), arm ratio {num(c.arm_ratio, '.3g')}"
    )
    opt = result.optimization
    if opt:
        ch = opt.chosen
        sides = ch.at_bound
        params = ", ".join(
            f"{k} = {num(x, '.4g')}" + (f" (on its {sides[k]} bound)" if k in sides else "")
            for k, x in ch.parameters.items()
        )
        what = f"chosen from a front of {len(opt.front)}" if len(opt.front) > 1 else "optimum"
        lines.append(f"optimised ({opt.objective}, {opt.evaluations} designs evaluated): {what}: {params}")
        if opt.default is not None:
            d = opt.default.cost
            lines.append(
                f"the spec's own design: added mass {num(d.added_mass, '.4g')} kg, added inertia "
                f"{num(d.added_inertia, '.4g')} kg m^2, peak torque {num(d.peak_torque, '.4g') if isinstance(d, BalancingCost) else 'n/a'} N m, "
                f"arm ratio {num(d.arm_ratio, '.3g')}"
                + (f" (outside the search: {'; '.join(opt.default.breaks)})" if opt.default.breaks else "")
            )
    if isinstance(v, ShakingCheck):
        lines.append(
            f"max shaking force {num(v.shaking_force_max, '.3e')} N (original {num(v.unbalanced_shaking_force_max, '.3e')}), "
            f"moment {num(v.shaking_moment_max, '.3e')} N m (original {num(v.unbalanced_shaking_moment_max, '.3e')}); "
            f"ratio {num(v.ratio, '.3e')}"
        )
    elif isinstance(result, TrajectoryResult):
        lines.append(
            f"phi from {ang(result.samples.phi[0], '.6g')} to {ang(result.phi_end, '.6g')} {angle_unit()}; invariant drift "
            f"{num(result.invariant_drift, '.2e')}"
        )
        lines.append(
            f"max shaking moment {num(v.shaking_moment_max, '.3e')} N m (normal motion "
            f"{num(v.normal_shaking_moment_max, '.3e')}); ratio {num(v.ratio, '.3e')}; max shaking force "
            f"{num(v.shaking_force_max, '.3e')} N"
        )
    g = result.gravity
    if g:
        lines.append(
            f"in a vertical plane: peak holding torque {num(max(g.peak_balanced), '.2e')} N m (original "
            f"{num(max(g.peak_original), '.4g')}): "
            + ("statically balanced too" if g.statically_balanced else "not statically balanced")
        )
    return Group(t, Text("\n".join(lines)))


def simulation_table(result: SimulationResult):
    from rich import box
    from rich.console import Group
    from rich.text import Text

    t = Table(title=f"{user(result.mechanism)}: simulation ({result.status})", box=box.SIMPLE_HEAD)
    for col in ("t (s)", "x (m)", "y (m)", f"phi ({angle_unit()})", "energy (J)"):
        t.add_column(col, justify="right")
    n = len(result.t)
    for k in sorted({0, n // 4, n // 2, 3 * n // 4, n - 1}):
        q = result.q[k]
        t.add_row(
            f"{num(result.t[k], '.4g')}",
            f"{num(q[0], '.6f')}",
            f"{num(q[1], '.6f')}",
            f"{ang(q[2], '.6f')}",
            f"{num(result.energy[k], '.10g')}",
        )
    return Group(
        t,
        Text(
            f"energy balance drift {num(result.energy_drift, '.2e')} (relative to {num(result.energy_scale, '.4g')} J); "
            f"rtol {result.settings.rtol:g}, atol {result.settings.atol:g}"
        ),
    )


def control_table(result: ControlResult):
    from rich import box
    from rich.console import Group
    from rich.text import Text

    t = Table(
        title=f"{user(result.mechanism)}: computed-torque control with {', '.join(result.actuators)} "
        f"(outputs: {result.outputs})",
        box=box.SIMPLE_HEAD,
    )
    for col in (
        "",
        "COM x (m)",
        "COM y (m)",
        "B1 x (m)",
        "B1 y (m)",
        f"theta1 ({angle_unit()})",
        f"phi ({angle_unit()})",
    ):
        t.add_column(col, justify="right")
    for row in result.table:
        t.add_row(
            row.state,
            f"{num(row.com[0], '.5f')}",
            f"{num(row.com[1], '.5f')}",
            f"{num(row.B1[0], '.5f')}",
            f"{num(row.B1[1], '.5f')}",
            f"{ang(row.theta1, '.5f')}",
            f"{ang(row.phi, '.5f')}",
        )
    e = result.final_error
    c = Table(title="Linearised controllability at the stable equilibria", box=box.SIMPLE_HEAD)
    for col in ("equilibrium", "actuators", "rank (of 6)", "sigma_min", "PBH margin", "controllable"):
        c.add_column(col, justify="right")
    for ctl in result.controllability:
        c.add_row(
            str(ctl.equilibrium),
            ",".join(ctl.actuators),
            str(ctl.rank),
            f"{num(ctl.sigma_min, '.2e')}",
            f"{num(ctl.pbh_margin, '.2e')}",
            "[green]yes[/]" if ctl.controllable else "[red]no[/]",
        )
    text = (
        f"{result.status}; final error: COM {num(e.position, '.3e')} m, phi {ang(e.angle, '.3e')} {angle_unit()}; peak torques "
        + ", ".join(
            f"{a} {num(v, '.4g')} N m" for a, v in zip(("A1", "A2", "A3"), result.peak_torques) if a in result.actuators
        )
    )
    return Group(t, Text(text), c)


def branches_table(result: BranchesResult):
    """The folds and branch points of `mechsyn branches` by parameter value, the branches' count, the capacity
    table of a load force and the switching table of a torque."""
    import math

    from rich.console import Group

    par = result.parameter
    t = Table(
        title=f"{user(result.mechanism)}: folds and branch points under {par.name} "
        f"[{num(par.range[0], '.4g')}, {num(par.range[1], '.4g')}] {par.unit}"
    )
    for col in ("event", f"parameter ({par.unit})", "x (m)", "y (m)", f"phi ({angle_unit()})", "branch"):
        t.add_column(col, justify="right")
    events = sorted(result.events, key=lambda e: e.parameter)
    # one format per column: 6 significant digits for the column's largest value, the same decimals in every row
    deg = angle_unit() == "deg"
    cols = [column([e.parameter for e in events], 6)] + [
        column([getattr(e.pose, k) for e in events], 6) for k in ("x", "y")
    ]
    cols.append(column([math.degrees(e.pose.phi) if deg else e.pose.phi for e in events], 6))
    for n, e in enumerate(events):
        t.add_row(e.kind, *(c[n] for c in cols), ",".join(str(b) for b in e.branches))
    pts = sum(len(b.points) for b in result.branches)
    parts: list[Any] = [
        t,
        Text(
            f"{len(result.branches)} branches ({pts} points) from {result.search.starts} equilibria at the spec's value"
        ),
    ]
    if result.capacity:
        pt = par.point or [0.0, 0.0]
        parts.append(
            capacity_table(
                result.capacity,
                f"Payload capacity: how much {user(par.name)} at "
                f"({num(pt[0], '.4g')}, {num(pt[1], '.4g')}) m may change each way before each "
                "stable state gives way",
            )
        )
    if result.switching is not None and result.switching_setup is not None:
        s = Table(title="Switching: hold just past the fold torque, then release")
        for col in ("actuator", "from", "fold torque (N m)", "event", "under the torque", "rests in after release"):
            s.add_column(col, justify="right")
        for r in result.switching:
            landed = r.lands_in
            under = (
                "-"
                if r.outcome != "rests" or landed is None
                else f"rests (branch of {landed.branch_of})"
                if landed.branch_of is not None
                else "rests"
            )
            s.add_row(
                r.actuator,
                str(r.from_),
                num(r.fold_torque, "+.6g") if r.fold_torque is not None else f"none {r.sign}",
                r.event or "-",
                under if r.outcome != "turns" else "turns about its joint",
                "-" if r.after_release is None else str(r.after_release),
            )
        d = result.switching_setup.damping
        parts += [s, Text(f"damping {', '.join(num(c, '.4g') for c in d.values)} N s/m ({d.source})")]
    return Group(*parts)


def fold_torques(result: TransferResult) -> list[float]:
    """The start state's fold torques under the actuator (N m), from the switching table's rows."""
    return [r.fold_torque for r in result.quasi_static.rows if r.fold_torque is not None]


def switch_table(result: TransferResult):
    """`mechsyn switch`: the profile against the quasi-static route, the distance to J, the fold torques."""
    from rich.console import Group

    t = Table(title=f"{user(result.mechanism)}: equilibrium {result.start} -> {result.to} with {result.actuator}")
    t.add_column("", justify="left")
    t.add_column("dynamic (this profile)", justify="right")
    t.add_column("quasi-static (switching table)", justify="right")
    comp = result.quasi_static.comparison
    qs = comp.quasi_static
    t.add_row(
        "peak torque (N m)",
        num(comp.dynamic.peak_torque, ".4g"),
        "no route" if qs is None else num(qs.peak_torque, ".4g"),
    )
    t.add_row("time (s)", num(comp.dynamic.time, ".4g"), "-" if qs is None else num(qs.time, ".4g"))
    e = result.final_error
    t.add_row(f"end: distance to J (m, {angle_unit()})", f"{num(e.position, '.2e')}, {ang(e.angle, '.2e')}", "")
    t.add_row("after settling (largest)", f"{num(e.position_after, '.2e')}, {ang(e.angle_after, '.2e')}", "")
    t.add_row("effort (N^2 m^2 s)", num(result.effort, ".4g"), "")
    folds = ", ".join(
        f"{r.sign}{num(abs(r.fold_torque), '.4g')} -> {r.after_release}"
        for r in result.quasi_static.rows
        if r.fold_torque is not None
    )
    return Group(
        t,
        Text(
            f"status: {result.status}; bound {num(result.bounds.max_torque, '.4g')} N m "
            f"({result.bounds.max_torque_source}); fold torques of {result.start} (N m -> rests in): "
            f"{folds or 'none in range'}"
        ),
    )


def synthesis_table(result: SynthesisResult):
    """`mechsyn synthesize`: each target against the design (its equilibrium, distance, margin, barrier and
    nearest fold), the design's equilibria and what the objective did."""
    from rich.console import Group

    from mechsyn.report.synthesis import fold_text, objective_line

    obj = result.objective
    t = Table(
        title=f"{user(result.mechanism)}: synthesis ({result.vary} varied, objective {obj.name}): {result.status}"
    )
    for col in (
        "target",
        "x (m)",
        "y (m)",
        f"phi ({angle_unit()})",
        "equilibrium",
        "distance (m)",
        "min eigenvalue (N/m)",
        "barrier (J)",
        "nearest fold",
    ):
        t.add_column(col, justify="right")
    rob = {r.target: r for r in result.robustness}
    for a in result.achieved:
        r = rob.get(a.target)
        fold = fold_text(r.nearest if r else None)
        x, y, phi = a.target_pose
        t.add_row(
            str(a.target),
            num(x, ".6f"),
            num(y, ".6f"),
            ang(phi, ".6f"),
            "none" if a.equilibrium is None else str(a.equilibrium),
            num(a.distance, ".1e"),
            num(a.min_eigenvalue, ".4g"),
            "none" if a.barrier is None else f"{num(a.barrier, '.3g')} -> {a.barrier_to}",
            fold,
        )
    eqs = result.equilibria.equilibria
    lines = [
        f"the design has {len(eqs)} equilibria, {sum(e.stable for e in eqs)} stable; margin asked "
        f"{num(result.margin, '.4g')} N/m; {result.iterations} optimiser iterations"
    ]
    lines.append(objective_line(obj))
    if result.miss:
        lines.append(f"miss: {result.miss}")
    return Group(t, Text("\n".join(lines)))


def mujoco_table(result: SpringCheck | FreeBaseCheck):
    """`mechsyn check-mujoco`: the damped runs from near each equilibrium, or the free-base motions."""
    from mechsyn.export.mujoco_check import SpringCheck

    if isinstance(result, SpringCheck):
        t = Table(title=f"MuJoCo check of {result.mechanism}: damped runs from near each equilibrium")
        for col in ("equilibrium", "stable", "confirmed", "distance (m)", "time (s)", "half step: distance (m)"):
            t.add_column(col, justify="right")
        for r, h in zip(result.equilibria, result.refined.equilibria):
            t.add_row(
                str(r.index),
                "yes" if r.stable else "saddle",
                ("settled" if r.stable else "left") if r.settled else "NO",
                num(r.distance, ".3e"),
                num(r.time, ".4g"),
                num(h.distance, ".3e"),
            )
        return t
    t = Table(title=f"MuJoCo check of {result.mechanism} ({result.design}) on a free base, zero gravity")
    for col in ("", "max base displacement (m)", f"max base rotation ({angle_unit()})"):
        t.add_column(col, justify="right")
    for name, motion in (("original", result.original), ("balanced", result.balanced)):
        t.add_row(name, num(motion.max_base_displacement, ".3e"), ang(motion.max_base_rotation, ".3e"))
    t.add_row("ratio", num(result.displacement_ratio, ".3e"), num(result.rotation_ratio, ".3e"))
    ref = result.refined
    t.add_row("ratio, half step", num(ref.displacement_ratio, ".3e"), num(ref.rotation_ratio, ".3e"))
    c, st = result.check, result.settings
    t.caption = (
        f"check {'passed' if c.passed else 'FAILED'}: worst ratio {num(c.ratio, '.3e')} (limit "
        f"{c.limit:g}); servo tracking error {num(result.tracking_error, '.2e')} rad; loop violation "
        f"{num(result.loop_violation, '.2e')} m; time step {st.timestep:g} s, {st.integrator}, MuJoCo "
        f"{st.mujoco}"
    )
    return t
