"""rich renderings of plain-data results (the CLI prints them; nothing here prints)."""

from __future__ import annotations

from typing import Any

from rich.table import Table


def fmt(v: Any, digits: int = 6) -> str:
    if isinstance(v, float):
        return f"{v:.{digits}g}"
    if isinstance(v, (list, tuple)):
        return "(" + ", ".join(fmt(x, digits) for x in v) + ")"
    return str(v)


def _flat(prefix: str, value: Any) -> list[str]:
    """key=value strings of a nested mapping, numbers formatted."""
    if isinstance(value, dict):
        out: list[str] = []
        for k, v in value.items():
            out += _flat(f"{prefix}.{k}" if prefix else str(k), v)
        return out
    return [f"{prefix}={fmt(_tolist(value))}"]


def summary_table(summary: dict[str, Any]) -> Table:
    t = Table(title=f"{summary['name']} ({summary['type']})", show_header=True)
    t.add_column("field")
    t.add_column("value (SI units, rad)")
    for key, value in summary.items():
        if key in ("name", "type") or value is None:
            continue
        if key in ("springs", "legs"):
            for i, item in enumerate(value):
                t.add_row(f"{key}[{i}]", ", ".join(_flat("", item)))
        elif isinstance(value, dict):
            t.add_row(key, ", ".join(_flat("", value)))
        else:
            t.add_row(key, fmt(_tolist(value)))
    return t


def _tolist(v: Any) -> Any:
    return v.tolist() if hasattr(v, "tolist") else v


JOINT_LETTER = {"revolute": "R", "prismatic": "P", "spring-prismatic": "S", "gear": "G"}


def mobility_table(results: list[dict[str, Any]]) -> Table:
    t = Table(title="Mobility: Gruebler-Kutzbach versus numeric rank",
              caption="joints: R revolute, P prismatic, S spring-prismatic, G gear pair")
    for col in ("mechanism", "type", "links", "joints", "gruebler", "numeric", "agree", "configuration"):
        t.add_column(col)
    for r in results:
        joints = " ".join(f"{n}{JOINT_LETTER[k]}" for k, n in r["joints"].items())
        agree = "[green]yes[/]" if r["agree"] else "[red]NO[/]"
        t.add_row(r["mechanism"], r["type"], str(r["links"]), joints, str(r["gruebler"]), str(r["numeric"]),
                  agree, r["configuration"])
    return t


def equilibria_table(result: dict[str, Any]):
    """Equilibria as a rich table, then the singular configurations and the search facts."""
    from rich.console import Group
    from rich.text import Text

    from rich import box

    t = Table(title=f"{result['mechanism']}: {len(result['equilibria'])} equilibria ({result['method']}), by energy",
              caption="pose of the platform frame (m, rad); spring forces F (N): + compressed, - tension; "
                      "no (k): unstable with Morse index k",
              box=box.SIMPLE_HEAD, padding=(0, 1), collapse_padding=True, show_edge=False)
    for col in ("#", "x", "y", "phi", "V (J)", "F1", "F2", "F3", "min eig", "stable"):
        t.add_column(col, justify="right", no_wrap=True)
    for i, e in enumerate(result["equilibria"]):
        p, f = e["pose"], e["spring_forces"]
        t.add_row(str(i), f"{p['x']:.4f}", f"{p['y']:.4f}", f"{p['phi']:.4f}", f"{e['energy']:.4g}",
                  f"{f[0]:+.2f}", f"{f[1]:+.2f}", f"{f[2]:+.2f}", f"{e['hessian_eigenvalues'][0]:.3g}",
                  "[green]yes[/]" if e["stable"] else f"[red]no[/] ({e['index']})")
    parts: list[Any] = [t]
    if result["singular"]:
        s = Table(title="Singular configurations: a collapsed spring (l = 0) holding the others",
                  box=box.SIMPLE_HEAD)
        for col in ("leg", "x (m)", "y (m)", "phi (rad)", "other force (N)", "capacity kL (N)"):
            s.add_column(col, justify="right")
        for c in result["singular"]:
            p = c["pose"]
            s.add_row(str(c["leg"]), f"{p['x']:.6f}", f"{p['y']:.6f}", f"{p['phi']:.6f}", f"{c['other_force']:.4g}",
                      f"{c['capacity']:.4g}")
        parts.append(s)
    parts.append(Text(search_summary(result)))
    return Group(*parts)


def search_summary(result: dict[str, Any]) -> str:
    s = result["search"]
    if result["method"] == "sqp":
        return (f"SQP: {s['starts']} starts, {s['function_evaluations']} function evaluations; found {s['found']} of "
                f"the {s['complete_set_size']} equilibria of the complete set, missed {len(s['missed'])}, "
                f"spurious {s['spurious']}.")
    if s["index_check"] is None:
        check = "not applicable: degenerate equilibria (a zero Hessian eigenvalue) have no Morse index"
    else:
        check = "balances" if s["index_check"] else "DOES NOT balance: the set may be incomplete"
    kept = f"{s['kept']} of {s['found']} equilibria inside the bounds. " if s.get("bounds") else ""
    worst = max((e["residual"] for e in result["equilibria"]), default=0.0)
    cert = ""
    if "non_isolated" in s:
        cert += (f" A continuous family of equilibria was found ({s['non_isolated']['count']} samples, in "
                 "search.non_isolated); only isolated equilibria are listed.")
    if "certificate" in s:
        c = s["certificate"]
        cert = (f" Interval certificate: {'PROVEN complete' if c['certified'] else 'not proven'} "
                f"({c['boxes']} boxes, {c['proven_unique']} of {c['roots']} roots proven unique"
                + (f", {c['added_by_certificate']} added by the proof" if c["added_by_certificate"] else "")
                + (f", {c['unresolved_boxes']} boxes unresolved" if c["unresolved_boxes"] else "") + ").")
    return (f"{kept}Largest |grad V| {worst:.1e}. Newton multistart: {s['starts']} starts in {s['rounds']} round(s), region |t - a0| <= "
            f"{s['region']['radius']:.4g} m around a0 = ({s['region']['center'][0]:.4g}, {s['region']['center'][1]:.4g}); "
            f"index sum {s['index_sum']} vs singular-curve sum {s['singular_index_sum']}: {check}.{cert}")


def balance_table(result: dict[str, Any]):
    from rich import box
    from rich.console import Group
    from rich.text import Text

    t = Table(title=f"{result['mechanism']}: reactionless design ({result['method']})", box=box.SIMPLE_HEAD,
              padding=(0, 1), collapse_padding=True, show_edge=False,
              caption="A, D, E in kg m^2; rotor a geared to the proximal link, b to link 4 (kg m^2)")
    for col in ("leg", "d1 m", "d2 m", "m1 kg", "m4 kg", "A", "D", "E", "rotor a", "rotor b"):
        t.add_column(col, justify="right", no_wrap=True)
    for i, leg in enumerate(result["legs"]):
        c = leg["coefficients"]
        rot_ = [f"{r['inertia']:.4g}" for r in leg.get("rotors", [])] or ["-", "-"]
        t.add_row(str(i + 1), f"{leg['d1']:.4f}", f"{leg['d2']:.4f}", f"{leg['m1']:.4f}", f"{leg['m4']:.4f}",
                  f"{c['A']:.4g}", f"{c['D']:.4g}", f"{c['E']:.0e}", *rot_)
    v = result["verification"]
    pr = result["platform_replacement"]
    lines = [f"added mass {result['added_mass']:.4g} kg, added rotor inertia {result.get('added_inertia', 0.0):.4g} kg m^2",
             f"platform replacement: {'satisfied' if pr['satisfied'] else 'NOT satisfied'} (inertia mismatch "
             f"{pr['inertia_mismatch']:.3g} kg m^2)"]
    if "unbalanced_shaking_force_max" in v:
        lines.append(f"max shaking force {v['shaking_force_max']:.3e} N (original {v['unbalanced_shaking_force_max']:.3e}), "
                     f"moment {v['shaking_moment_max']:.3e} N m (original {v['unbalanced_shaking_moment_max']:.3e}); "
                     f"ratio {v['ratio']:.3e}")
    else:
        lines.append(f"phi from {result['samples']['phi'][0]:.6g} to {result['phi_end']:.6g} rad; invariant drift "
                     f"{result['invariant_drift']:.2e}")
        lines.append(f"max shaking moment {v['shaking_moment_max']:.3e} N m (normal motion "
                     f"{v['normal_shaking_moment_max']:.3e}); ratio {v['ratio']:.3e}; max shaking force "
                     f"{v['shaking_force_max']:.3e} N")
    return Group(t, Text("\n".join(lines)))


def simulation_table(result: dict[str, Any]):
    from rich import box
    from rich.console import Group
    from rich.text import Text

    t = Table(title=f"{result['mechanism']}: simulation ({result['status']})", box=box.SIMPLE_HEAD)
    for col in ("t (s)", "x (m)", "y (m)", "phi (rad)", "energy (J)"):
        t.add_column(col, justify="right")
    n = len(result["t"])
    for k in sorted({0, n // 4, n // 2, 3 * n // 4, n - 1}):
        q = result["q"][k]
        t.add_row(f"{result['t'][k]:.4g}", f"{q[0]:.6f}", f"{q[1]:.6f}", f"{q[2]:.6f}", f"{result['energy'][k]:.10g}")
    return Group(t, Text(f"energy balance drift {result['energy_drift']:.2e} (relative to {result['energy_scale']:.4g} J); "
                         f"rtol {result['settings']['rtol']:g}, atol {result['settings']['atol']:g}"))


def control_table(result: dict[str, Any]):
    from rich import box
    from rich.console import Group
    from rich.text import Text

    t = Table(title=f"{result['mechanism']}: computed-torque control with {', '.join(result['actuators'])} "
                    f"(outputs: {result['outputs']})", box=box.SIMPLE_HEAD)
    for col in ("", "COM x (m)", "COM y (m)", "B1 x (m)", "B1 y (m)", "theta1 (rad)", "phi (rad)"):
        t.add_column(col, justify="right")
    for row in result["table"]:
        t.add_row(row["state"], f"{row['com'][0]:.5f}", f"{row['com'][1]:.5f}", f"{row['B1'][0]:.5f}",
                  f"{row['B1'][1]:.5f}", f"{row['theta1']:.5f}", f"{row['phi']:.5f}")
    e = result["final_error"]
    c = Table(title="Linearised controllability at the stable equilibria", box=box.SIMPLE_HEAD)
    for col in ("equilibrium", "actuators", "rank (of 6)", "sigma_min", "PBH margin", "controllable"):
        c.add_column(col, justify="right")
    for row in result["controllability"]:
        c.add_row(str(row["equilibrium"]), ",".join(row["actuators"]), str(row["rank"]), f"{row['sigma_min']:.2e}",
                  f"{row['pbh_margin']:.2e}", "[green]yes[/]" if row["controllable"] else "[red]no[/]")
    text = (f"{result['status']}; final error: COM {e['position']:.3e} m, phi {e['angle']:.3e} rad; peak torques "
            + ", ".join(f"{a} {v:.4g} N m" for a, v in zip(("A1", "A2", "A3"), result["peak_torques"]) if a in result["actuators"]))
    return Group(t, Text(text), c)
