"""The analysis of one sweep design and its key figures (one table row), and a batch of rows.
Theory: [commands/sweep.md](../../../docs/commands/sweep.md#key-figures).
"""

from __future__ import annotations

import math
from typing import Any

from mechsyn.errors import AnalysisError, SpecError
from mechsyn.schema.loader import validate_data
from mechsyn.schema.yaml_source import Located
from mechsyn.sweep.designs import PathT, design_data

COLUMNS: dict[str, list[tuple[str, str]]] = {
    "equilibria": [
        ("count", "int64"),
        ("stable", "int64"),
        ("index_check", "bool"),
        ("min_stable_eigenvalue", "float64"),
        ("lowest_energy", "float64"),
    ],
    "counterrotation": [
        ("d1", "float64"),
        ("d2", "float64"),
        ("added_mass", "float64"),
        ("added_inertia", "float64"),
        ("shaking_ratio", "float64"),
        ("torque_ratio", "float64"),
    ],
    "trajectory": [("phi_end", "float64"), ("invariant_drift", "float64"), ("ratio", "float64")],
    "dof": [("gruebler", "int64"), ("numeric", "int64"), ("agree", "bool")],
}


def columns(analysis: str, context: dict | None = None) -> list[tuple[str, str]]:
    """The key-figure columns (name, type) of an analysis (tolerance: from its nominal states)."""
    if analysis == "tolerance":
        assert context is not None
        return [("stable", "int64")] + [
            (f"state{j}_{name}", kind)
            for j in range(len(context["states"]))
            for name, kind in (
                ("exists", "bool"),
                ("x", "float64"),
                ("y", "float64"),
                ("phi", "float64"),
                ("barrier", "float64"),
            )
        ]
    return COLUMNS[analysis]


def key_figures(analysis: str, spec, context: dict | None = None, nominal=None) -> dict[str, Any]:
    """The analysis's key figures for one validated spec (AnalysisError when it cannot be done); tolerance
    also takes the plan's context and the nominal spec."""
    if analysis == "tolerance":
        from mechsyn.sweep.tolerance import sample_figures

        assert context is not None and nominal is not None
        return sample_figures(spec, nominal, context)
    if analysis == "equilibria":
        from mechsyn.statics.equilibria import Search, equilibria

        r = equilibria(spec)
        assert isinstance(r.search, Search)  # the Newton search's result
        stable = [e for e in r.equilibria if e.stable]
        return {
            "count": len(r.equilibria),
            "stable": len(stable),
            "index_check": bool(r.search.index_check),
            "min_stable_eigenvalue": min((e.hessian_eigenvalues_normalized[0] for e in stable), default=None),
            "lowest_energy": min((e.energy for e in r.equilibria), default=None),
        }
    if analysis == "counterrotation":
        from mechsyn.balance.counterrotation import counterrotation

        c = counterrotation(spec)
        return {
            "d1": max(leg.d1 for leg in c.legs),
            "d2": max(leg.d2 for leg in c.legs),
            "added_mass": c.cost.added_mass,
            "added_inertia": c.cost.added_inertia,
            "shaking_ratio": c.verification.ratio,
            "torque_ratio": c.cost.torque_ratio,
        }
    if analysis == "trajectory":
        from mechsyn.balance.trajectory import plan

        t = plan(spec)
        return {"phi_end": t.phi_end, "invariant_drift": t.invariant_drift, "ratio": t.verification.ratio}
    if analysis == "dof":
        from mechsyn.mobility import mobility

        m = mobility(spec)
        return {"gruebler": m.gruebler, "numeric": m.numeric, "agree": m.agree}
    raise ValueError(analysis)


def _finite(row: dict[str, Any]) -> dict[str, Any]:
    return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in row.items()}


def rows(
    base: dict,
    paths: list[PathT],
    fields: list[str],
    values,
    start: int,
    analysis: str,
    source: str,
    context: dict | None = None,
) -> list[dict[str, Any]]:
    """Rows of designs start, start + 1, ...: {"design", <fields>, "status", "error", <key figures>}."""
    from mechsyn import _core

    _core.set_threads(1)  # the sweep's workers are one process per core: no threads of their own
    out = []
    empty = {name: None for name, _ in columns(analysis, context)}
    nominal = validate_data(Located(base), f"{source} (nominal)") if analysis == "tolerance" else None
    for j, row in enumerate(values):
        index = start + j
        record: dict[str, Any] = {"design": index, **{f: float(v) for f, v in zip(fields, row)}}
        name = f"{source} design {index}"
        try:
            spec = validate_data(Located(design_data(base, paths, row)), name)
            figures = key_figures(analysis, spec, context, nominal)
            record.update(status="ok", error=None, **empty)
            record.update(_finite(figures))
        except SpecError as exc:
            reason = "; ".join(f"{p.path}: {p.reason}" if p.path else p.reason for p in exc.problems)
            record.update(status="error", error=f"invalid design: {reason}", **empty)
        except AnalysisError as exc:
            record.update(status="error", error=str(exc), **empty)
        except Exception as exc:  # noqa: BLE001 - one design must not lose a sweep; the row says what happened
            record.update(status="error", error=f"unexpected {type(exc).__name__} (please report it): {exc}", **empty)
        out.append(record)
    return out
