"""Phrases of a synthesis result shared by its table and its Markdown report."""

from __future__ import annotations

from typing import TYPE_CHECKING

from mechsyn.report.numbers import num

if TYPE_CHECKING:  # the result types, for annotations: importing them would slow every command's start
    from mechsyn.synthesis.stable_states import Fold, RobustSummary


def fold_text(near: Fold | None) -> str:
    """A target's nearest fold: the parameter and its change (a percentage of the value for a stiffness or
    free length; metres, and the percentage of the frame length, for an anchor coordinate), and its event (LP
    a fold, BP a branch point)."""
    if not near:
        return "none within range"
    rel = num(100 * near.relative_change, "+.3g")
    kind = f" ({near.event})" if near.event else ""
    if "anchors" in near.parameter:
        return f"{near.parameter} {num(near.change, '+.3g')} m ({rel} % of l){kind}"
    return f"{near.parameter} {rel} %{kind}"


def loss_text(change: float | None, event: str | None) -> str:
    """One way of a robustness row: the relative change (a percentage) and its event, LP or BP."""
    if change is None:
        return "none"
    return num(100 * change, "+.4g") + " %" + (f" ({event})" if event else "")


def objective_line(obj: RobustSummary) -> str:
    """One sentence on what the robustness objective did."""
    head = f"objective {obj.name} ({obj.label})"
    floors = [f"barrier >= {num(obj.min_barrier, '.4g')} J"] if obj.min_barrier is not None else []
    floors += [f"nearest fold >= {num(obj.min_tolerance, '.4g')}"] if obj.min_tolerance is not None else []
    if floors:
        head += ", floors " + ", ".join(floors)
    if obj.status in ("skipped", "not run"):
        return f"{head}: {obj.status}" + (f" ({obj.reason})" if obj.reason else "")
    parts = []
    if obj.start_barrier is not None and obj.final_barrier is not None:
        parts.append(f"smallest barrier {num(obj.start_barrier, '.3g')} -> {num(obj.final_barrier, '.3g')} J")
    if obj.start_tolerance is not None and obj.final_tolerance is not None:
        parts.append(f"nearest fold {num(obj.start_tolerance, '.3g')} -> {num(obj.final_tolerance, '.3g')}")
    return f"{head}: {obj.status} in {obj.rounds} rounds" + (f"; {', '.join(parts)}" if parts else "")
