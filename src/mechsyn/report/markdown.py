"""Markdown reports (report.md) from plain-data results."""

from __future__ import annotations

from typing import TYPE_CHECKING

from mechsyn.report.numbers import num

if TYPE_CHECKING:  # the result types, for annotations: importing them would slow every command's start
    from mechsyn.mobility import MobilityResult
    from mechsyn.model.summary import SpringRPRSummary
    from mechsyn.balance.counterrotation import CounterRotationResult
    from mechsyn.balance.trajectory import TrajectoryResult
    from mechsyn.dynamics.control import ControlResult
    from mechsyn.dynamics.simulate import SimulationResult
    from mechsyn.dynamics.transfer import TransferResult
    from mechsyn.statics.branches import BranchesResult
    from mechsyn.statics.equilibria import EquilibriaResult
    from mechsyn.statics.payload import Capacity
    from mechsyn.synthesis.stable_states import SynthesisResult


def warning_lines(w: list[str]) -> list[str]:
    """Engineering warnings as a Markdown list (nothing when there are none)."""
    return (["## Warnings", ""] + [f"- {x}" for x in w] + [""]) if w else []


def figure_lines(figures: list[tuple[str, str]]) -> list[str]:
    """Markdown image lines with captions for (file name, caption) pairs."""
    out: list[str] = []
    for name, caption in figures:
        out += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return out


def page(lines: list[str], figures: list[tuple[str, str]]) -> str:
    """A report.md: its `lines`, then its figures with their captions."""
    return "\n".join(lines + figure_lines(figures)) + "\n"


def mobility_report(results: list[MobilityResult]) -> str:
    from mechsyn.report.tables import mobility_grid

    grid = mobility_grid(results)
    lines = [
        "# Mobility report",
        "",
        "Gruebler-Kutzbach M = 3(n - 1 - j) + sum f against the nullity of the closure-constraint Jacobian.",
        "",
        *grid.markdown(),
        f"*{grid.caption}.*",
        "",
    ]
    return "\n".join(lines) + "\n"


def spring_parameters(summary: SpringRPRSummary) -> list[str]:
    """The mechanism's parameters (a `mechsyn.model.summary` of a spring-3rpr spec) as Markdown lines."""
    pt = lambda p: f"({num(p[0], '.6g')}, {num(p[1], '.6g')})"
    lines = [
        "## Mechanism",
        "",
        "| quantity | value |",
        "|---|---|",
        "| base anchors A1, A2, A3 (m, world frame) | " + ", ".join(pt(p) for p in summary.base_anchors) + " |",
        "| platform anchors P1, P2, P3 (m, platform frame) | "
        + ", ".join(pt(p) for p in summary.platform_anchors)
        + " |",
        f"| platform mass (kg) | {num(summary.mass, '.6g')} |",
        f"| platform inertia about its COM (kg m^2) | {num(summary.inertia, '.6g')}"
        + (" (uniform plate)" if summary.inertia_default else "")
        + " |",
        f"| platform COM (m, platform frame) | {pt(summary.com)} |",
        "",
        "| spring | stiffness k (N/m) | free length L (m) | damping (N s/m) |",
        "|---|---|---|---|",
    ]
    for i, sp in enumerate(summary.springs):
        lines.append(
            f"| {i + 1} | {num(sp.stiffness, '.6g')} | {num(sp.free_length, '.6g')} | {num(sp.damping, '.6g')} |"
        )
    return lines + [""]


def equilibria_report(result: EquilibriaResult, figures: list[tuple[str, str]]) -> str:
    """report.md for `mechsyn equilibria`; `figures` are (file name, caption)."""
    from mechsyn.report.tables import search_summary

    lines = [f"# Equilibria of {result.mechanism}", ""]
    if result.model is not None:
        lines += spring_parameters(result.model)
    lines += [
        "## Equilibria",
        "",
        f"Method: `{result.method}`. {search_summary(result)}",
        "",
        "Pose (x, y, phi) of the platform frame in m and rad; spring forces F in N, positive = compressed; "
        "Hessian eigenvalues of V in the coordinates (x, y, phi), units N/m (translation), N m/rad "
        "(rotation) mixed; |grad V| in N and N m combined.",
        "",
    ]
    for w in result.warnings:
        lines.append(f"- **warning**: {w}")
    if result.warnings:
        lines.append("")
    lines += [
        "| id | x (m) | y (m) | phi (rad) | energy (J) | F1 (N) | F2 (N) | F3 (N) | Hessian eigenvalues | stable | index | abs(grad V) | springs through the platform |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for e in result.equilibria:
        p, f = e.pose, e.spring_forces
        eig = ", ".join(f"{num(v, '.4g')}" for v in e.hessian_eigenvalues)
        ident = "new" if e.id is None else e.id
        crossing = ", ".join(map(str, e.springs_through_platform)) or "-"
        lines.append(
            f"| {ident} | {num(p.x, '.6f')} | {num(p.y, '.6f')} | {num(p.phi, '.6f')} | {num(e.energy, '.6g')} | {num(f[0], '+.4f')} | "
            f"{num(f[1], '+.4f')} | {num(f[2], '+.4f')} | {eig} | "
            f"{'degenerate' if e.degenerate else 'yes' if e.stable else 'no'} | "
            f"{'-' if e.degenerate else e.index} | {num(e.residual, '.2e')} | {crossing} |"
        )
    if result.singular:
        lines += [
            "",
            "## Singular configurations (a spring at zero length)",
            "",
            "| leg | x (m) | y (m) | phi (rad) | other springs' force (N) | capacity k L (N) |",
            "|---|---|---|---|---|---|",
        ]
        for c in result.singular:
            p = c.pose
            lines.append(
                f"| {c.leg} | {num(p.x, '.6f')} | {num(p.y, '.6f')} | {num(p.phi, '.6f')} | {num(c.other_force, '.4g')} | "
                f"{num(c.capacity, '.4g')} |"
            )
    if result.landscape:
        lines += [
            "",
            "## Energy barriers",
            "",
            "From every index-1 saddle, the steepest-descent paths along its unstable eigenvector both ways end "
            "at the two stable states it joins; a state's barrier is the lowest saddle above it minus its "
            "energy (the work of a quasi-static switch). Path length in m, phi counted as ell phi.",
            "",
            "| stable state | barrier (J) | over saddle | leads to | path length (m) |",
            "|---|---|---|---|---|",
        ]
        for way in result.landscape.lowest:
            lines.append(
                f"| {way.from_} | {num(way.barrier, '.6g')} | {way.saddle} | {way.to} | {num(way.path_length, '.4g')} |"
            )
        odd = [d for d in result.landscape.saddles if d.reason is not None]
        lines += [f"- saddle {d.saddle}: {d.reason}" for d in odd]
    if result.payload:
        lines += capacity_lines(
            result.payload,
            "The largest force at the platform COM along the direction, on top "
            "of the spec's loads, that each stable state carries (N), where it gives way and where "
            "the gradient flow just past it comes to rest (m, rad).",
        )
    from mechsyn.statics.equilibria import SQPSearch

    if isinstance(result.search, SQPSearch) and result.search.missed:
        lines += ["", "## Missed by SQP", ""]
        lines += [
            f"- x = {num(p.x, '.6f')}, y = {num(p.y, '.6f')}, phi = {num(p.phi, '.6f')}" for p in result.search.missed
        ]
    if figures:
        lines += ["", "## Figures", ""]
    return page(lines, figures)


def _verdict_lines(result: CounterRotationResult | TrajectoryResult) -> list[str]:
    """The design's verdict first: reactionless, or not and why."""
    v = result.verdict
    if v.reactionless:
        return [
            f"**Reactionless**: its own verification leaves {result.verification.ratio:.3g} times the "
            f"original's shaking (limit {v.limit:g}).",
            "",
        ]
    return [f"**Not reactionless**: {v.reason}.", ""]


def balance_report(result: CounterRotationResult, figures: list[tuple[str, str]]) -> str:
    """report.md for `mechsyn balance --method counterrotation`: the workshop's design table."""
    v, pr = result.verification, result.platform_replacement
    lines = [
        f"# Reactionless design of {result.mechanism} (counter-rotations)",
        "",
        *_verdict_lines(result),
        f"Layout: {result.layout}.",
        "",
        "Positions of bodies are given as (alpha, beta): COM = O_i + alpha b1 + beta b2, with b1 along the "
        "proximal link and b2 along the distal link (m). Inertias about each body's COM.",
        "",
        "## Legs",
        "",
    ]
    for i, leg in enumerate(result.legs):
        c = leg.coefficients
        lines += [
            f"### Leg {i + 1} (base O{i + 1} at ({num(leg.base[0], '.6g')}, {num(leg.base[1], '.6g')}) m)",
            "",
            f"- scaled lengths: d1 = {num(leg.d1, '.6g')} m (counterweight arms), d2 = {num(leg.d2, '.6g')} m "
            f"(parallelogram offset); m1 = {num(leg.m1, '.6g')} kg, m4 = {num(leg.m4, '.6g')} kg",
            "- link lengths: " + ", ".join(f"{k} {num(v_, '.6g')} m" for k, v_ in leg.link_lengths.items()),
            "- counterweights at the far ends: "
            + ", ".join(f"{k} {num(v_, '.6g')} kg" for k, v_ in leg.counterweights.items()),
            f"- H_O coefficients: A = {num(c.A, '.6g')}, B = {num(c.B, '.3g')}, D = {num(c.D, '.6g')}, E = {num(c.E, '.3g')} (kg m^2)",
            "",
            "| body | mass (kg) | inertia (kg m^2) | frame | alpha (m) | beta (m) |",
            "|---|---|---|---|---|---|",
        ]
        for b in leg.bodies:
            lines.append(
                f"| {b.name} | {num(b.mass, '.6g')} | {num(b.inertia, '.6g')} | {b.frame} | {num(b.com[0], '.6g')} | "
                f"{num(b.com[1], '.6g')} |"
            )
        lines += ["", "| rotor at O_i | inertia (kg m^2) | geared to | gear ratio |", "|---|---|---|---|"]
        for r in leg.rotors:
            lines.append(f"| {r.name} | {num(r.inertia, '.6g')} | {r.geared_to} | {r.gear_ratio:g} |")
        lines.append("")
    lines += cost_lines(result)
    lines += optimization_lines(result)
    lines += [
        "## Platform replacement by three point masses",
        "",
        f"- point mass m_P/3 = {num(pr.point_mass, '.6g')} kg at each joint; COM offset "
        f"({num(pr.com_offset[0], '.3g')}, {num(pr.com_offset[1], '.3g')}) m",
        f"- inertia: platform {num(pr.inertia_platform, '.6g')}, point masses {num(pr.inertia_point_masses, '.6g')}, "
        f"mismatch {num(pr.inertia_mismatch, '.3g', tiny=1e-12 * abs(pr.inertia_platform))} kg m^2 -> {'satisfied' if pr.satisfied else '**not satisfied**: expect a residual shaking moment'}",
        "",
        "## Verification (inverse dynamics along balance.trajectory)",
        "",
        "| | balanced | original | ratio |",
        "|---|---|---|---|",
        f"| max shaking force (N) | {num(v.shaking_force_max, '.3e')} | {num(v.unbalanced_shaking_force_max, '.3e')} | {num(v.force_ratio, '.3e')} |",
        f"| max shaking moment (N m) | {num(v.shaking_moment_max, '.3e')} | {num(v.unbalanced_shaking_moment_max, '.3e')} | {num(v.moment_ratio, '.3e')} |",
        "",
        f"Mobility of the balanced mechanism: Gruebler {result.mobility.gruebler}, numeric {result.mobility.numeric}.",
        "",
    ]
    lines += warning_lines(result.warnings)
    return page(lines, figures)


def cost_lines(result: CounterRotationResult | TrajectoryResult) -> list[str]:
    """The cost table of a balanced design against the original (`mechsyn.balance.cost`)."""
    c = result.cost
    a = c.per_actuator
    rotors = " (rotors reflected through their gears, k^2 I_r, and" if result.method == "counterrotation" else " (the"
    lines = [
        "## Cost",
        "",
        "| | balanced | original | ratio |",
        "|---|---|---|---|",
        f"| added mass (kg) | {num(c.added_mass, '.4g')} | | {num(c.added_mass_ratio, '.3g')} of the moving mass |",
        f"| added inertia (kg m^2){rotors} added links about their joints) | {num(c.added_inertia, '.4g')} | | "
        f"{num(c.added_inertia_ratio, '.3g')} of the original's |",
        *(
            [
                f"| rotors' own inertia, sum I_r (kg m^2) | {num(c.rotor_inertia, '.4g')} | | reflected: "
                f"{num(c.reflected_rotor_inertia, '.4g')} |"
            ]
            if result.method == "counterrotation"
            else []
        ),
        f"| peak actuator torque (N m) | {num(c.peak_torque, '.4g')} | {num(c.peak_torque_original, '.4g')} | "
        f"{num(c.torque_ratio, '.3g')} |",
        f"| largest RMS actuator torque (N m) | {num(c.rms_torque, '.4g')} | {num(c.rms_torque_original, '.4g')} | "
        f"{num(c.rms_torque / c.rms_torque_original, '.3g') if c.rms_torque_original > 0 else ''} |",
        f"| peak kinetic energy | | | {num(c.kinetic_energy_ratio, '.3g')} |",
        f"| longest counterweight link / longest leg link | {num(c.arm_ratio, '.3g')} | | |",
        "",
        "| actuator | peak (N m) | peak original (N m) | RMS (N m) | RMS original (N m) |",
        "|---|---|---|---|---|",
    ]
    lines += (
        [
            f"| A{i + 1} | {num(a.peak[i], '.4g')} | {num(a.peak_original[i], '.4g')} | {num(a.rms[i], '.4g')} | "
            f"{num(a.rms_original[i], '.4g')} |"
            for i in range(3)
        ]
        if a is not None
        else []
    )
    lines += [
        "",
        "Torques: inverse dynamics with the three base joints actuated, no gravity, along the "
        "verification motion (positive counter-clockwise on the proximal link).",
        "",
    ]
    return lines + gravity_lines(result)


def gravity_lines(result: CounterRotationResult | TrajectoryResult) -> list[str]:
    """The static torques in a vertical plane (`mechsyn.balance.gravity`)."""
    g = result.gravity
    if not g:
        return []
    lines = [
        "## In a vertical plane",
        "",
        f"Gravity ({num(g.g[0], '.6g')}, {num(g.g[1], '.6g')}) m/s^2 in the mechanism plane: the static "
        "torques that hold each design up along the motion, and the inverse dynamics with them.",
        "",
        "| actuator | holding, balanced (N m) | holding, original (N m) | with dynamics, balanced (N m) | "
        "with dynamics, original (N m) |",
        "|---|---|---|---|---|",
    ]
    for i in range(3):
        lines.append(
            f"| A{i + 1} | {num(g.peak_balanced[i], '.3g')} | {num(g.peak_original[i], '.4g')} | "
            f"{num(g.peak_with_dynamics_balanced[i], '.4g')} | {num(g.peak_with_dynamics_original[i], '.4g')} |"
        )
    return lines + [
        "",
        f"**{'Statically balanced' if g.statically_balanced else 'Not statically balanced'}**: "
        f"{g.note} (peak holding torque ratio balanced/original {num(g.ratio, '.2e')}).",
        "",
    ]


def optimization_lines(result: CounterRotationResult | TrajectoryResult) -> list[str]:
    """How the design was chosen (`mechsyn balance --optimize`): objective, bounds, the chosen design
    against the spec's own, and the front."""
    opt = result.optimization
    if not opt:
        return []
    from mechsyn.balance.objectives import COSTS

    keys = tuple((c.key, c.heading) for c in COSTS) + (("arm_ratio", "arm ratio"),)
    names = list(opt.bounds)
    lines = [
        "## Optimisation",
        "",
        f"Objective: **{opt.objective}**; {opt.optimizer}; {opt.evaluations} "
        f"designs evaluated. Counterweight links at most {opt.max_arm_ratio:g} times the leg's longest link.",
        "",
        "| parameter | lower bound | upper bound | chosen | spec's design |",
        "|---|---|---|---|---|",
    ]
    default = opt.default
    for n in names:
        lo, hi = opt.bounds[n]
        d = num(default.parameters[n], ".6g") if default else ""
        side = opt.chosen.at_bound.get(n)
        chosen = num(opt.chosen.parameters[n], ".6g") + (f" (on its {side} bound)" if side else "")
        lines.append(f"| {n} | {num(lo, '.6g')} | {num(hi, '.6g')} | {chosen} | {d} |")
    lines += ["", "| | chosen | spec's design |", "|---|---|---|"]
    for k, label in keys:
        if not opt.chosen.cost.has(k):
            continue  # the trajectory method's search leaves the torque out (the chosen design's is under Cost)
        d = num(default.cost.value(k), ".4g") if default else "(none)"
        lines.append(f"| {label} | {num(opt.chosen.cost.value(k), '.4g')} | {d} |")
    lines.append("")
    if default and default.breaks:
        lines += [f"The spec's own design is outside what the search allows: {'; '.join(default.breaks)}.", ""]
    if len(opt.front) > 1:
        lines += [
            f"The Pareto front holds {len(opt.front)} non-dominated designs (all in result.json, each verified: "
            f"largest shaking ratio {num(max(d.shaking_ratio for d in opt.front), '.2e')}); the chosen one "
            "is nearest the ideal point with each objective scaled to [0, 1] over the front. balanced.yaml is the "
            "chosen design as a spec: `mechsyn balance balanced.yaml` reproduces it.",
            "",
        ]
    else:
        lines += [
            f"Shaking ratio of the optimum: {num(opt.chosen.shaking_ratio, '.2e')}. balanced.yaml is the chosen "
            "design as a spec: `mechsyn balance balanced.yaml` reproduces it.",
            "",
        ]
    return lines


def synthesis_report(result: SynthesisResult, figures: list[tuple[str, str]]) -> str:
    """report.md of `mechsyn synthesize`: targets, the design, the whole equilibrium set, robustness."""
    from mechsyn.report.synthesis import fold_text, loss_text, objective_line

    lines = [
        f"# Synthesis of {result.mechanism}: {result.status}",
        "",
        f"Varied: {result.vary}; margin {num(result.margin, '.4g')} N/m (least eigenvalue of the Hessian, "
        f"rotations scaled by the frame length); only the targets stable: {'yes' if result.only else 'no'}; "
        f"{result.iterations} optimiser iterations.",
        "",
        objective_line(result.objective) + ".",
        "",
    ]
    if result.miss:
        lines += [f"**Not met**: {result.miss}. The design below is the closest found.", ""]
    lines += [f"- {n}" for n in result.notes] + ([""] if result.notes else [])
    near = {r.target: r.nearest for r in result.robustness}
    lines += [
        "What keeps each target: its energy barrier (the lowest saddle above it, J, and the state a switch over "
        "it leads to) and its nearest fold (the smallest change of one stiffness, free length or anchor coordinate "
        "that ends it).",
        "",
        "| target | barrier (J) | leads to | nearest fold | x (m) | y (m) | phi (rad) | equilibrium | distance "
        "to it (m) | least eigenvalue (N/m) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for a in result.achieved:
        x, y, p = a.target_pose
        eq = "none" if a.equilibrium is None else a.equilibrium
        fold = fold_text(near.get(a.target))
        barrier = "none" if a.barrier is None else num(a.barrier, ".4g")
        leads = "-" if a.barrier_to is None else a.barrier_to
        lines.append(
            f"| {a.target} | {barrier} | {leads} | {fold} | {num(x, '.6g')} | {num(y, '.6g')} | "
            f"{num(p, '.6g')} | {eq} | {num(a.distance, '.2e')} | {num(a.min_eigenvalue, '.4g')} |"
        )
    eqs = result.equilibria.equilibria
    lines += [
        "",
        f"## The whole equilibrium set of the design ({len(eqs)}, {sum(e.stable for e in eqs)} stable)",
        "",
        "| id | x (m) | y (m) | phi (rad) | energy (J) | stable |",
        "|---|---|---|---|---|---|",
    ]
    for e in eqs:
        q = e.pose
        lines.append(
            f"| {e.id} | {num(q.x, '.6f')} | {num(q.y, '.6f')} | {num(q.phi, '.6f')} | "
            f"{num(e.energy, '.6g')} | {'yes' if e.stable else 'no'} |"
        )
    lines += [
        "",
        "## Robustness",
        "",
        "The change of one parameter (the others held) at which each target state "
        "stops being stable (its nearest fold), relative to the parameter's value for a stiffness (searched "
        "from 0.1 x to 10 x) or free length (0.01 x to 10 x), and to the frame length for an anchor coordinate "
        "(within one frame length), and what happens there: LP, a fold, where the state vanishes and the "
        "platform snaps; BP, a branch point, where it turns unstable as other branches cross it.",
        "",
        "| target | parameter | value | relative to | decrease | increase |",
        "|---|---|---|---|---|---|",
    ]
    for r in result.robustness:
        for row in r.parameters:
            dec, inc = loss_text(row.decrease, row.decrease_event), loss_text(row.increase, row.increase_event)
            lines.append(
                f"| {r.target} | {row.parameter} | {num(row.value, '.6g')} | "
                f"{num(row.relative_to, '.6g')} | {dec} | {inc} |"
            )
    lines += [
        "",
        "The design as a spec: [synthesized.yaml](synthesized.yaml) (`mechsyn equilibria synthesized.yaml` "
        "confirms it).",
        "",
    ]
    return page(lines, figures)


def capacity_lines(rows: list[Capacity], intro: str) -> list[str]:
    """Payload capacities (`mechsyn.statics.payload.Capacity` rows) as a Markdown section."""
    from mechsyn.report.tables import capacity_cell

    lines = [
        "",
        "## Payload capacity",
        "",
        intro + " A state that carries every value searched shows `> F`, F the largest searched; LP is a "
        "fold (the state vanishes and the platform snaps), BP a branch point (the state turns into a saddle and "
        "the platform moves on to the branch born there).",
        "",
        f"| stable state | along | capacity ({rows[0].unit if rows else 'N'}) | event | gives way at (x, y, phi) | "
        "comes to rest at (x, y, phi) |",
        "|---|---|---|---|---|---|",
    ]
    pose = lambda q: "-" if q is None else f"({num(q[0], '.6f')}, {num(q[1], '.6f')}, {num(q[2], '.6f')})"  # noqa: E731
    for c in rows:
        d = c.direction
        lines.append(
            f"| {c.state} | ({num(d[0], '.3g')}, {num(d[1], '.3g')}) | {capacity_cell(c)} | "
            f"{c.event or '-'} | {pose(c.fold_pose)} | "
            f"{pose(c.snaps_to)} |"
        )
    lines += [
        f"- state {c.state} along ({num(c.direction[0], '.3g')}, {num(c.direction[1], '.3g')}): its "
        f"branch ends first ({c.ends})"
        for c in rows
        if c.ends
    ]
    return lines


def branches_report(result: BranchesResult, figures: list[tuple[str, str]]) -> str:
    """report.md of `mechsyn branches`: the parameter, the events, the branches, the capacity table."""
    par = result.parameter
    lines = [
        f"# Equilibrium branches of {result.mechanism} under {par.name}",
        "",
        f"Range [{num(par.range[0], '.6g')}, {num(par.range[1], '.6g')}] {par.unit}, from the "
        f"{result.search.starts} equilibria at the spec's value {num(par.nominal, '.6g')} {par.unit}.",
        "",
        "| event | parameter | x (m) | y (m) | phi (rad) | branch | residual |",
        "|---|---|---|---|---|---|---|",
    ]
    for e in sorted(result.events, key=lambda e: e.parameter):
        p = e.pose
        lines.append(
            f"| {e.kind} | {num(e.parameter, '.10g')} | {num(p.x, '.6f')} | {num(p.y, '.6f')} | "
            f"{num(p.phi, '.6f')} | {', '.join(map(str, e.branches))} | {num(e.residual, '.1e')} |"
        )
    lines += ["", "| branch | points | stable points | ends |", "|---|---|---|---|"]
    for b in result.branches:
        lines.append(f"| {b.id} | {len(b.points)} | {sum(pt.stable for pt in b.points)} | {b.end} |")
    if result.capacity:
        pt = par.point or [0.0, 0.0]
        lines += capacity_lines(
            result.capacity,
            f"How much the force {par.name} at the platform point "
            f"({num(pt[0], '.4g')}, {num(pt[1], '.4g')}) m may change each way before each stable "
            "state gives way: the first fold or branch point along its branch (N), and where the "
            "gradient flow just past it comes to rest (m, rad).",
        )
    lines.append("")
    if result.switching is not None:
        lines += switching_lines(result)
    return page(lines, figures)


def switching_lines(result: BranchesResult) -> list[str]:
    """The switching table of `mechsyn branches --actuator` as Markdown."""
    setup = result.switching_setup
    if setup is None or result.switching is None:
        return []
    pr, d = setup.protocol, setup.damping
    lines = [
        "## Switching with one actuator",
        "",
        f"Each stable state is held at {pr.jump:g} x its fold torque from the fold pose at rest, until the "
        f"platform rests (or, when it keeps turning about the actuated joint, until the end of its first swing), "
        f"then the torque is released and the damped platform comes to rest. Damping "
        f"{', '.join(num(c, '.4g') for c in d.values)} N s/m: {d.source}.",
        "",
        "| actuator | from | sign | fold torque (N m) | event | under the torque | rests in |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result.switching:
        if r.outcome == "rests" and r.lands_in is not None:
            b, p = r.lands_in.branch_of, r.lands_in.pose
            under = f"rests at ({num(p.x, '.4f')}, {num(p.y, '.4f')}, {num(p.phi, '.4f')})" + (
                f" on the branch of {b}" if b is not None else ""
            )
        else:
            under = "turns about its joint" if r.outcome == "turns" else r.outcome
        fold = num(r.fold_torque, ".8g") if r.fold_torque is not None else "-"
        lines.append(
            f"| {r.actuator} | {r.from_} | {r.sign} | {fold} | {r.event or '-'} | {under} | "
            f"{'-' if r.after_release is None else r.after_release} |"
        )
    edges = result.switching_graph or []
    lines += [
        "",
        "Reachable with one actuator: "
        + (", ".join(f"{e.from_} -> {e.to} ({e.actuator})" for e in edges) if edges else "none")
        + ".",
        "",
    ]
    return lines


def switch_report(result: TransferResult, figures: list[tuple[str, str]]) -> str:
    """report.md of `mechsyn switch`."""
    b, e, v = result.bounds, result.final_error, result.verification
    comp = result.quasi_static.comparison
    qs = comp.quasi_static
    lines = [
        f"# {result.mechanism}: stable equilibrium {result.start} -> {result.to} with {result.actuator} alone",
        "",
        f"Status: **{result.status}**. A piecewise-linear torque on {b.segments} segments over {num(b.duration, '.4g')} s, "
        f"|torque| <= {num(b.max_torque, '.6g')} N m ({b.max_torque_source}), least effort, found by multiple "
        "shooting; [profile.csv](profile.csv) is the profile for `mechsyn simulate --torque-profile`.",
        "",
        f"Simulated (DOP853, the spec's damping {v.status}): at the end of the profile the platform is "
        f"{num(e.position, '.3e')} m and {num(e.angle, '.3e')} rad from equilibrium {result.to}; in the "
        f"{num(v.settle_time, '.3g')} s of free motion after it, at most {num(e.position_after, '.3e')} m and "
        f"{num(e.angle_after, '.3e')} rad.",
        "",
        "| route | peak torque (N m) | time (s) |",
        "|---|---|---|",
        f"| dynamic (this profile) | {num(comp.dynamic.peak_torque, '.4g')} | {num(comp.dynamic.time, '.4g')} |",
        (
            "| quasi-static (hold past the fold, release) | no single push of this actuator leads there | - |"
            if qs is None
            else f"| quasi-static (hold past the fold, release) | {num(qs.peak_torque, '.4g')} | {num(qs.time, '.4g')} (under the torque) |"
        ),
        "",
        f"Effort: {num(result.effort, '.4g')} N^2 m^2 s.",
        "",
    ]
    return page(lines, figures)


def trajectory_report(result: TrajectoryResult, figures: list[tuple[str, str]], animation: str | None = None) -> str:
    """report.md for `mechsyn balance --method trajectory`; `animation`: the GIF's file name, linked."""
    v, inv = result.verification, result.invariant
    s = result.samples
    lines = [
        f"# Momentum-preserving motion of {result.mechanism} (no counter-rotations)",
        "",
        *_verdict_lines(result),
        f"Layout of the balanced legs: {result.layout}.",
        "",
        "The orientation phi holds G = sum_i (A_i theta_i + D_i theta_(i+3)) + dI phi at its start value, "
        f"C = {num(inv.C, '.12g')}, with dI = {num(inv.platform_inertia_correction, '.6g')} kg m^2 (platform inertia "
        "minus that of its three point masses).",
        "",
        f"- path from ({num(s.x[0], '.6g')}, {num(s.y[0], '.6g')}) m to ({num(s.x[-1], '.6g')}, {num(s.y[-1], '.6g')}) m in "
        f"{num(s.t[-1], '.6g')} s; phi from {num(s.phi[0], '.6g')} to {num(result.phi_end, '.6g')} rad",
        f"- invariant drift: {num(result.invariant_drift, '.3e')}",
        "",
        "| | planned | normal (phi interpolated) |",
        "|---|---|---|",
        f"| max shaking moment (N m) | {num(v.shaking_moment_max, '.3e')} | {num(v.normal_shaking_moment_max, '.3e')} |",
        f"| max shaking force (N) | {num(v.shaking_force_max, '.3e')} | {num(v.normal_shaking_force_max, '.3e')} |",
        "",
        f"Ratio planned / normal shaking moment: {num(v.ratio, '.3e')}.",
        "",
        "## Legs",
        "",
        "| leg | d1 (m) | d2 (m) | m1 (kg) | m4 (kg) | A (kg m^2) | D (kg m^2) |",
        "|---|---|---|---|---|---|---|",
    ]
    for i, leg in enumerate(result.legs):
        c = leg.coefficients
        lines.append(
            f"| {i + 1} | {num(leg.d1, '.6g')} | {num(leg.d2, '.6g')} | {num(leg.m1, '.6g')} | {num(leg.m4, '.6g')} | "
            f"{num(c.A, '.6g')} | {num(c.D, '.6g')} |"
        )
    lines.append("")
    lines += cost_lines(result)
    lines += optimization_lines(result)
    lines += warning_lines(result.warnings)
    lines += figure_lines(figures)
    if animation:
        lines += [
            f"Animation of the planned motion: [{animation}]({animation})",
            "",
            f"![Planned motion]({animation})",
            "",
        ]
    return "\n".join(lines) + "\n"


def simulation_report(result: SimulationResult, figures: list[tuple[str, str]]) -> str:
    st = result.settings
    lines = [
        f"# Simulation of {result.mechanism}",
        "",
        f"- start pose {result.start.pose} (m, m, rad), velocity {result.start.velocity} (m/s, m/s, rad/s)",
        f"- torques at A1..A3: {st.torques} N m; spring damping {st.damping} N s/m",
        f"- {st.method}, rtol {st.rtol:g}, atol {st.atol:g}, duration {st.duration:g} s: {result.status}",
        f"- energy balance drift: {num(result.energy_drift, '.3e')} (relative to {num(result.energy_scale, '.6g')} J)",
        "",
    ]
    return page(lines, figures)


def control_report(result: ControlResult, figures: list[tuple[str, str]]) -> str:
    e = result.final_error
    lines = [
        f"# Computed-torque control of {result.mechanism}",
        "",
        f"Actuators {', '.join(result.actuators)}, outputs `{result.outputs}`, from {result.start_label} "
        f"to {result.target_label}; {result.status}.",
        "",
        "| state | COM x (m) | COM y (m) | B1 x (m) | B1 y (m) | theta1 (rad) | phi (rad) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in result.table:
        lines.append(
            f"| {r.state} | {num(r.com[0], '.5f')} | {num(r.com[1], '.5f')} | {num(r.B1[0], '.5f')} | {num(r.B1[1], '.5f')} | "
            f"{num(r.theta1, '.5f')} | {num(r.phi, '.5f')} |"
        )
    lines += [
        "",
        f"Final error: COM {num(e.position, '.3e')} m, phi {num(e.angle, '.3e')} rad. Peak torques (N m): "
        + ", ".join(f"A{i + 1} {num(v, '.4g')}" for i, v in enumerate(result.peak_torques))
        + ".",
        "",
        "## Linearised controllability",
        "",
        "| equilibrium | actuators | rank | sigma_min | PBH margin | controllable |",
        "|---|---|---|---|---|---|",
    ]
    for c in result.controllability:
        lines.append(
            f"| {c.equilibrium} | {','.join(c.actuators)} | {c.rank} | {num(c.sigma_min, '.2e')} | "
            f"{num(c.pbh_margin, '.2e')} | {'yes' if c.controllable else 'no'} |"
        )
    lines.append("")
    lines += warning_lines(result.warnings)
    return page(lines, figures)
