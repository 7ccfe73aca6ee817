"""Markdown reports (report.md) from plain-data results."""

from __future__ import annotations

from typing import Any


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
        for name, caption in figures:
            lines += [f"![{caption}]({name})", "", f"*{caption}*", ""]
    return "\n".join(lines) + "\n"
