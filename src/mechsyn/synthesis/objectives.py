"""The synthesis objectives: one vocabulary for the spec, the command line, the optimiser and the report.

Theory: [theory/robust-synthesis.md](../../../docs/theory/robust-synthesis.md).
"""

from __future__ import annotations

import enum


class Objective(str, enum.Enum):
    """What `mechsyn synthesize` maximises once the targets are stable equilibria.

    - ``margin``: nothing beyond the request: the least change of the given design that makes every target
      a stable equilibrium with the eigenvalue margin;
    - ``barrier``: the smallest energy barrier of the target states (J);
    - ``tolerance``: the smallest relative distance of a target state to a fold, over every stiffness, free
      length and anchor coordinate (first order in the optimiser; the report gives the continuation's).
    """

    margin = "margin"
    barrier = "barrier"
    tolerance = "tolerance"

    @property
    def label(self) -> str:
        return {
            "margin": "least change with the eigenvalue margin",
            "barrier": "smallest energy barrier",
            "tolerance": "smallest relative distance to a fold",
        }[self.value]

    @property
    def unit(self) -> str:
        return {"margin": "N/m", "barrier": "J", "tolerance": "relative change"}[self.value]


DEFAULT = Objective.barrier
