"""What a balancing optimisation returns: the verified front, the chosen design and the spec's own design.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#the-cheapest-design).
"""

from __future__ import annotations

from dataclasses import dataclass

from mechsyn.balance.cost import BalancingCost, StaticCost


@dataclass(frozen=True)
class FrontDesign:
    """One design of the front: its free parameters (m4 kg, a1, a2, gear_ratio), those on a bound ("lower" or
    "upper"), its cost (without the per-actuator breakdown) and its verified shaking ratio balanced/original."""

    parameters: dict[str, float]
    at_bound: dict[str, str]
    cost: BalancingCost | StaticCost
    shaking_ratio: float


@dataclass(frozen=True)
class SpecDesign:
    """The spec's own design, for comparison: its parameters, its cost, and why the search would not allow it
    (`breaks`: a parameter outside its bounds, an arm above max_arm_ratio; empty when it is allowed)."""

    parameters: dict[str, float]
    cost: BalancingCost | StaticCost
    breaks: list[str]


@dataclass(frozen=True)
class Optimization:
    """`mechsyn balance --optimize`: the objective and method, the optimiser, the searched bounds, the arm
    constraint, the evaluations made, the verified front (one design for a single objective), the chosen design
    and its index, the spec's own design (None without one) and the warnings (a chosen parameter on a bound)."""

    objective: str
    method: str
    optimizer: str
    bounds: dict[str, tuple[float, float]]
    max_arm_ratio: float
    evaluations: int
    front: list[FrontDesign]
    chosen: FrontDesign
    chosen_index: int
    default: SpecDesign | None
    warnings: list[str]
