"""Markdown reports (report.md) from plain-data results."""

from __future__ import annotations

from typing import Any


def figure_lines(figures: list[tuple[str, str]]) -> list[str]:
    """Markdown image lines with captions for (file name, caption) pairs."""
    out: list[str] = []
    for name, caption in figures:
        out += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return out


def mobility_report(results: list[dict[str, Any]]) -> str:
    lines = ["# Mobility report", "",
             "Gruebler-Kutzbach M = 3(n - 1 - j) + sum f against the nullity of the closure-constraint Jacobian.", "",
             "| mechanism | type | links | joints | Gruebler | numeric | agree | configuration |",
             "|---|---|---|---|---|---|---|---|"]
    for r in results:
        joints = ", ".join(f"{n} {k}" for k, n in r["joints"].items())
        lines.append(f"| {r['mechanism']} | {r['type']} | {r['links']} | {joints} | {r['gruebler']} | "
                     f"{r['numeric']} | {'yes' if r['agree'] else '**no**'} | {r['configuration']} |")
    lines.append("")
    for r in results:
        if not r["agree"]:
            lines += [f"- **{r['mechanism']}**: {r['diagnosis']}."]
    return "\n".join(lines) + "\n"


def equilibria_report(result: dict[str, Any], figures: list[tuple[str, str]]) -> str:
    """report.md for `mechsyn equilibria`; `figures` are (file name, caption)."""
    from mechsyn.report.tables import search_summary

    lines = [f"# Equilibria of {result['mechanism']}", "",
             f"Method: `{result['method']}`. {search_summary(result)}", "",
             "Pose (x, y, phi) of the platform frame in m and rad; spring forces in N, positive = compressed.", "",
             "| # | x | y | phi | energy (J) | F1 | F2 | F3 | Hessian eigenvalues | stable | index | abs(grad V) |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, e in enumerate(result["equilibria"]):
        p, f = e["pose"], e["spring_forces"]
        eig = ", ".join(f"{v:.4g}" for v in e["hessian_eigenvalues"])
        lines.append(f"| {i} | {p['x']:.6f} | {p['y']:.6f} | {p['phi']:.6f} | {e['energy']:.6g} | {f[0]:+.4f} | "
                     f"{f[1]:+.4f} | {f[2]:+.4f} | {eig} | {'yes' if e['stable'] else 'no'} | {e['index']} | "
                     f"{e['residual']:.2e} |")
    if result["singular"]:
        lines += ["", "## Singular configurations (a spring at zero length)", "",
                  "| leg | x | y | phi | other springs' force (N) | capacity k L (N) |", "|---|---|---|---|---|---|"]
        for c in result["singular"]:
            p = c["pose"]
            lines.append(f"| {c['leg']} | {p['x']:.6f} | {p['y']:.6f} | {p['phi']:.6f} | {c['other_force']:.4g} | "
                         f"{c['capacity']:.4g} |")
    if result["method"] == "sqp" and result["search"]["missed"]:
        lines += ["", "## Missed by SQP", ""]
        lines += [f"- x = {p['x']:.6f}, y = {p['y']:.6f}, phi = {p['phi']:.6f}" for p in result["search"]["missed"]]
    if figures:
        lines += ["", "## Figures", ""]
        lines += figure_lines(figures)
    return "\n".join(lines) + "\n"


def balance_report(result: dict[str, Any], figures: list[tuple[str, str]]) -> str:
    """report.md for `mechsyn balance --method counterrotation`: the workshop's design table."""
    v, pr = result["verification"], result["platform_replacement"]
    lines = [f"# Reactionless design of {result['mechanism']} (counter-rotations)", "",
             f"Layout: {result['layout']}.", "",
             "Positions of bodies are given as (alpha, beta): COM = O_i + alpha b1 + beta b2, with b1 along the "
             "proximal link and b2 along the distal link (m). Inertias about each body's COM.", "",
             "## Legs", ""]
    for i, leg in enumerate(result["legs"]):
        c = leg["coefficients"]
        lines += [f"### Leg {i + 1} (base O{i + 1} at ({leg['base'][0]:.6g}, {leg['base'][1]:.6g}) m)", "",
                  f"- scaled lengths: d1 = {leg['d1']:.6g} m (counterweight arms), d2 = {leg['d2']:.6g} m "
                  f"(parallelogram offset); m1 = {leg['m1']:.6g} kg, m4 = {leg['m4']:.6g} kg",
                  "- link lengths: " + ", ".join(f"{k} {v_:.6g} m" for k, v_ in leg["link_lengths"].items()),
                  "- counterweights at the far ends: " + ", ".join(f"{k} {v_:.6g} kg" for k, v_ in leg["counterweights"].items()),
                  f"- H_O coefficients: A = {c['A']:.6g}, B = {c['B']:.3g}, D = {c['D']:.6g}, E = {c['E']:.3g} (kg m^2)",
                  "", "| body | mass (kg) | inertia (kg m^2) | frame | alpha (m) | beta (m) |", "|---|---|---|---|---|---|"]
        for b in leg["bodies"]:
            lines.append(f"| {b['name']} | {b['mass']:.6g} | {b['inertia']:.6g} | {b['frame']} | {b['com'][0]:.6g} | "
                         f"{b['com'][1]:.6g} |")
        lines += ["", "| rotor at O_i | inertia (kg m^2) | geared to | gear ratio |", "|---|---|---|---|"]
        for r in leg["rotors"]:
            lines.append(f"| {r['name']} | {r['inertia']:.6g} | {r['geared_to']} | {r['gear_ratio']:g} |")
        lines.append("")
    lines += ["## Cost", "", f"- added mass (links 1 and 4 of all legs): {result['added_mass']:.6g} kg",
              f"- added inertia (all rotors): {result['added_inertia']:.6g} kg m^2", "",
              "## Platform replacement by three point masses", "",
              f"- point mass m_P/3 = {pr['point_mass']:.6g} kg at each joint; COM offset "
              f"({pr['com_offset'][0]:.3g}, {pr['com_offset'][1]:.3g}) m",
              f"- inertia: platform {pr['inertia_platform']:.6g}, point masses {pr['inertia_point_masses']:.6g}, "
              f"mismatch {pr['inertia_mismatch']:.3g} kg m^2 -> {'satisfied' if pr['satisfied'] else '**not satisfied**: expect a residual shaking moment'}",
              "", "## Verification (inverse dynamics along balance.trajectory)", "",
              "| | balanced | original | ratio |", "|---|---|---|---|",
              f"| max shaking force (N) | {v['shaking_force_max']:.3e} | {v['unbalanced_shaking_force_max']:.3e} | {v['force_ratio']:.3e} |",
              f"| max shaking moment (N m) | {v['shaking_moment_max']:.3e} | {v['unbalanced_shaking_moment_max']:.3e} | {v['moment_ratio']:.3e} |",
              "", f"Mobility of the balanced mechanism: Gruebler {result['mobility']['gruebler']}, numeric "
              f"{result['mobility']['numeric']}.", ""]
    lines += figure_lines(figures)
    return "\n".join(lines) + "\n"


def trajectory_report(result: dict[str, Any], figures: list[tuple[str, str]]) -> str:
    """report.md for `mechsyn balance --method trajectory`."""
    v, inv = result["verification"], result["invariant"]
    s = result["samples"]
    lines = [f"# Momentum-preserving motion of {result['mechanism']} (no counter-rotations)", "",
             f"Layout of the balanced legs: {result['layout']}.", "",
             "The orientation phi holds G = sum_i (A_i theta_i + D_i theta_(i+3)) + dI phi at its start value, "
             f"C = {inv['C']:.12g}, with dI = {inv['platform_inertia_correction']:.6g} kg m^2 (platform inertia "
             "minus that of its three point masses).", "",
             f"- path from ({s['x'][0]:.6g}, {s['y'][0]:.6g}) m to ({s['x'][-1]:.6g}, {s['y'][-1]:.6g}) m in "
             f"{s['t'][-1]:.6g} s; phi from {s['phi'][0]:.6g} to {result['phi_end']:.6g} rad",
             f"- invariant drift: {result['invariant_drift']:.3e}",
             "", "| | planned | normal (phi interpolated) |", "|---|---|---|",
             f"| max shaking moment (N m) | {v['shaking_moment_max']:.3e} | {v['normal_shaking_moment_max']:.3e} |",
             f"| max shaking force (N) | {v['shaking_force_max']:.3e} | {v['normal_shaking_force_max']:.3e} |",
             "", f"Ratio planned / normal shaking moment: {v['ratio']:.3e}.", "", "## Legs", "",
             "| leg | d1 (m) | d2 (m) | m1 (kg) | m4 (kg) | A (kg m^2) | D (kg m^2) |", "|---|---|---|---|---|---|---|"]
    for i, leg in enumerate(result["legs"]):
        c = leg["coefficients"]
        lines.append(f"| {i + 1} | {leg['d1']:.6g} | {leg['d2']:.6g} | {leg['m1']:.6g} | {leg['m4']:.6g} | "
                     f"{c['A']:.6g} | {c['D']:.6g} |")
    lines.append("")
    lines += figure_lines(figures)
    return "\n".join(lines) + "\n"


def simulation_report(result: dict[str, Any], figures: list[tuple[str, str]]) -> str:
    st = result["settings"]
    lines = [f"# Simulation of {result['mechanism']}", "",
             f"- start pose {result['start']['pose']} (m, m, rad), velocity {result['start']['velocity']} (m/s, m/s, rad/s)",
             f"- torques at A1..A3: {st['torques']} N m; spring damping {st['damping']} N s/m",
             f"- {st['method']}, rtol {st['rtol']:g}, atol {st['atol']:g}, duration {st['duration']:g} s: {result['status']}",
             f"- energy balance drift: {result['energy_drift']:.3e} (relative to {result['energy_scale']:.6g} J)", ""]
    lines += figure_lines(figures)
    return "\n".join(lines) + "\n"


def control_report(result: dict[str, Any], figures: list[tuple[str, str]]) -> str:
    e = result["final_error"]
    lines = [f"# Computed-torque control of {result['mechanism']}", "",
             f"Actuators {', '.join(result['actuators'])}, outputs `{result['outputs']}`, from {result['start_label']} "
             f"to {result['target_label']}; {result['status']}.", "",
             "| state | COM x | COM y | B1 x | B1 y | theta1 | phi |", "|---|---|---|---|---|---|---|"]
    for r in result["table"]:
        lines.append(f"| {r['state']} | {r['com'][0]:.5f} | {r['com'][1]:.5f} | {r['B1'][0]:.5f} | {r['B1'][1]:.5f} | "
                     f"{r['theta1']:.5f} | {r['phi']:.5f} |")
    lines += ["", f"Final error: COM {e['position']:.3e} m, phi {e['angle']:.3e} rad. Peak torques (N m): "
              + ", ".join(f"A{i + 1} {v:.4g}" for i, v in enumerate(result["peak_torques"])) + ".", "",
              "## Linearised controllability", "", "| equilibrium | actuators | rank | sigma_min | PBH margin | controllable |",
              "|---|---|---|---|---|---|"]
    for r in result["controllability"]:
        lines.append(f"| {r['equilibrium']} | {','.join(r['actuators'])} | {r['rank']} | {r['sigma_min']:.2e} | "
                     f"{r['pbh_margin']:.2e} | {'yes' if r['controllable'] else 'no'} |")
    lines.append("")
    lines += figure_lines(figures)
    return "\n".join(lines) + "\n"
