"""Result tables as CSV: one header row whose names carry the SI unit, then one row per entry, every number
at full precision (the shortest text that reads back to the same double). For spreadsheets and pandas."""

from __future__ import annotations

import csv
import io
from typing import TYPE_CHECKING, Any, Iterable

if TYPE_CHECKING:  # the result types, for annotations: importing them would slow every command's start
    from mechsyn.statics.branches import BranchesResult
    from mechsyn.statics.equilibria import EquilibriaResult


def _text(rows: Iterable[list[Any]], header: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for r in rows:
        w.writerow(["" if v is None else repr(v) if isinstance(v, float) else v for v in r])
    return buf.getvalue()


def equilibria_csv(result: EquilibriaResult) -> str:
    """One row per equilibrium: id, pose, energy, spring forces (+ compressed), Hessian eigenvalues (SI, mixed
    units as in the JSON), stability, Morse index (empty when degenerate), springs through the platform."""
    header = [
        "id",
        "x_m",
        "y_m",
        "phi_rad",
        "energy_J",
        "F1_N",
        "F2_N",
        "F3_N",
        "eig1",
        "eig2",
        "eig3",
        "min_eig_normalized",
        "stable",
        "index",
        "degenerate",
        "springs_through_platform",
    ]
    rows = []
    for e in result.equilibria:
        p = e.pose
        rows.append(
            [
                e.id,
                p.x,
                p.y,
                p.phi,
                e.energy,
                *e.spring_forces,
                *e.hessian_eigenvalues,
                e.hessian_eigenvalues_normalized[0],
                e.stable,
                None if e.degenerate else e.index,
                e.degenerate,
                " ".join(map(str, e.springs_through_platform)),
            ]
        )
    return _text(rows, header)


def events_csv(result: BranchesResult) -> str:
    """The folds (LP) and branch points (BP) of `mechsyn branches`, by parameter value."""
    unit = result.parameter.unit.replace(" ", "")
    header = ["kind", f"parameter_{unit}", "x_m", "y_m", "phi_rad", "branches"]
    rows = [
        [e.kind, e.parameter, e.pose.x, e.pose.y, e.pose.phi, " ".join(map(str, e.branches))]
        for e in sorted(result.events, key=lambda e: e.parameter)
    ]
    return _text(rows, header)


def branch_points_csv(result: BranchesResult) -> str:
    """Every point of every branch: branch id, parameter, pose, stability."""
    unit = result.parameter.unit.replace(" ", "")
    header = ["branch", f"parameter_{unit}", "x_m", "y_m", "phi_rad", "stable"]
    rows = [
        [b.id, pt.parameter, pt.pose.x, pt.pose.y, pt.pose.phi, pt.stable] for b in result.branches for pt in b.points
    ]
    return _text(rows, header)


def switching_csv(result: BranchesResult) -> str:
    """The switching table: per actuator, stable state and torque sign, the fold torque and where the platform
    rests after the release (an equilibrium id; empty when it does not come to rest at one)."""
    header = ["actuator", "from", "sign", "fold_torque_Nm", "event", "outcome", "after_release"]
    rows = [
        [r.actuator, r.from_, r.sign, r.fold_torque, r.event, r.outcome, r.after_release]
        for r in result.switching or []
    ]
    return _text(rows, header)
