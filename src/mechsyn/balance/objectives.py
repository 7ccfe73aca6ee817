"""The balancing objectives: one vocabulary for the spec, the command line, the optimiser, the tables, the
report and the figures. Theory: [theory/balancing.md](../../../docs/theory/balancing.md#the-cheapest-design).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass


@dataclass(frozen=True)
class Cost:
    """One cost of balancing: its key in a result's `cost`, what it is, and its unit."""

    key: str
    label: str
    unit: str

    @property
    def heading(self) -> str:
        """`label (unit)`, as a table column or an axis names it."""
        return f"{self.label} ({self.unit})"


COSTS = (
    Cost("added_mass", "added mass", "kg"),
    Cost("added_inertia", "added inertia", "kg m^2"),
    Cost("peak_torque", "peak actuator torque", "N m"),
)


class BalanceObjective(str, enum.Enum):
    """What `mechsyn balance --optimize` minimises: one cost, or (``pareto``) the front over all three."""

    mass = "mass"
    inertia = "inertia"
    torque = "torque"
    pareto = "pareto"

    @property
    def cost(self) -> Cost | None:
        """The cost it minimises (None for the Pareto front)."""
        return {"mass": COSTS[0], "inertia": COSTS[1], "torque": COSTS[2]}.get(self.value)


DEFAULT = BalanceObjective.mass
SINGLE = tuple(o for o in BalanceObjective if o.cost is not None)  # the objectives of one cost
