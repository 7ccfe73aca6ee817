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


def summary_table(summary: dict[str, Any]) -> Table:
    t = Table(title=f"{summary['name']} ({summary['type']})", show_header=True)
    t.add_column("field")
    t.add_column("value (SI units, rad)")
    for key, value in summary.items():
        if key in ("name", "type") or value is None:
            continue
        if key in ("springs", "legs"):
            for i, item in enumerate(value):
                t.add_row(f"{key}[{i}]", ", ".join(f"{k}={fmt(_tolist(v))}" for k, v in item.items()))
        elif isinstance(value, dict):
            t.add_row(key, ", ".join(f"{k}={fmt(_tolist(v))}" for k, v in value.items()))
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
