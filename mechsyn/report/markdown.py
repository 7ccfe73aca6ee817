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
