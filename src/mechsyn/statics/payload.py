"""Payload capacity: how large a force at the platform COM each stable state carries before it gives way.
Theory: [theory/loads.md](../../../docs/theory/loads.md#payload-capacity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from mechsyn.model.geometry import frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics import symmetry
from mechsyn.statics.energy import derivatives, energy_gradient_hessian
from mechsyn.statics.normalize import frame_of

DOWN = (0.0, -1.0)
MAX_FACTOR = 10.0  # the search for a capacity goes up to this x k_sum ell (N)
SMALLEST_STEP = 1e-9  # relative to the largest payload searched: below it the bracket is bisected
# a rest is a stable equilibrium when the least eigenvalue of its normalised Hessian is above this (round-off is
# ~1e-15 there); below it the flow has only slowed down near a saddle (just past a pitchfork its unstable
# direction is nearly flat), and it is stepped off along that direction, ESCAPE (normalised) at a time
STABLE_REST = 1e-9
ESCAPE = 1e-3
ESCAPES = 8


@dataclass(frozen=True)
class Capacity:
    """One stable state's payload capacity: `capacity` (N) of a force along `direction` at the COM, or
    absent when it carries every payload up to `searched` (N); the pose where it gives way (m, m, rad)
    and the pose it snaps into (absent when the descent found no rest)."""

    state: int
    pose: list[float]
    direction: list[float]
    searched: float
    capacity: float | None = None
    fold_pose: list[float] | None = None
    snaps_to: list[float] | None = None
    event: str | None = None  # the event where it gives way: LP (a fold) or BP (a branch point)
    unit: str = "N"  # of `capacity` and `searched`: N for a force, m/s^2 for gravity
    ends: str | None = None  # when its branch ends inside the range still stable: why (a collapse, a failure)


def with_payload(model: SpringRPRModel, force: np.ndarray) -> SpringRPRModel:
    """`model` with `force` (2,) (N, world frame) added at the COM (on top of its gravity slot)."""
    forces = np.array(model.forces, float)
    if forces[1, 0] == 0 and forces[1, 1] == 0:
        forces[1, 2:] = model.com
    forces[1, :2] += force
    return replace(model, forces=frozen(forces))


@dataclass(frozen=True)
class Along:
    """The continuation problem of a payload of magnitude F (N) along the unit `direction` at the COM."""

    model: SpringRPRModel
    direction: np.ndarray
    ell: float

    def model_at(self, F: float) -> SpringRPRModel:
        return with_payload(self.model, F * self.direction)

    def derivatives(self, F: float, q: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        return derivatives(self.model_at(F), q)

    def slope(self, F: float, q: np.ndarray) -> np.ndarray:
        # grad V is linear in F: d(grad V)/dF is what one more unit of payload adds to the core's gradient
        m = self.model_at(F)
        return energy_gradient_hessian(with_payload(m, self.direction), q)[1] - energy_gradient_hessian(m, q)[1]


def _stable(model: SpringRPRModel, q: np.ndarray, ell: float) -> bool:
    """Stable with a margin: the smallest eigenvalue of S H S above 1e-12 k_max."""
    from mechsyn.statics.continuation import _min_eig

    return _min_eig(model, q, ell) > 1e-12 * float(np.max(model.stiffness))


def capacity(model: SpringRPRModel, state: int, q0: np.ndarray, direction=DOWN, max_steps: int = 4000) -> Capacity:
    """The payload capacity of the stable equilibrium near q0 of `model` (the module's theory page): natural
    continuation (`mechsyn.statics.continuation.natural`) in the payload's magnitude."""
    from mechsyn.statics.continuation import End, Steps, natural

    d = np.asarray(direction, float)
    d = d / math.hypot(*d)
    ell = frame_of(model).ell
    top = MAX_FACTOR * float(np.sum(model.stiffness)) * ell
    out = Capacity(state, [float(v) for v in q0], d.tolist(), top)

    stable = lambda m, q: _stable(m, q, ell)
    steps = Steps(top / 1000.0, 2.0, SMALLEST_STEP * top, True, max_steps)
    mirrors = [m for m in symmetry.mirrors(model) if symmetry.keeps_force(m, d, model.com)]
    r = natural(Along(model, d, ell), stable, 0.0, top, np.asarray(q0, float), steps, mirrors)
    if r.stop.end is not End.LOST:
        return out
    assert r.beyond is not None and r.event is not None
    last = r.points[-1]
    snaps = released(with_payload(model, r.beyond * (1 + 1e-6) * d), last.q, r.event.kind, ell)
    return replace(out, capacity=last.p, fold_pose=last.q.tolist(), snaps_to=snaps, event=r.event.kind)


def released(model: SpringRPRModel, q: np.ndarray, kind: str, ell: float) -> list[float] | None:
    """Where the platform comes to rest (m, m, rad) once the state at the pose q gives way: the gradient flow of
    `model` (the design just past the event) from q, or from q moved 1e-4 ell along the softest direction of
    S H S at a branch point (`kind` "BP"), since a flow from a mirror-symmetric pose keeps its symmetry."""
    start = np.asarray(q, float)
    if kind == "BP":
        S = np.array([ell, ell, 1.0])
        _, V = np.linalg.eigh(S[:, None] * derivatives(model, start)[2] * S[None, :])
        start = start + 1e-4 * S * V[:, 0]
    return rest_from(model, start)


def rest_from(model: SpringRPRModel, q: np.ndarray) -> list[float] | None:
    """Where the gradient flow of `model` from the pose q comes to rest in a stable equilibrium (m, m, rad), or
    None when the descent finds none: where the flow stops at a point that is not one (its Hessian's least
    normalised eigenvalue at most STABLE_REST), it goes on from ESCAPE further along that eigenvector, the way
    it was heading, up to ESCAPES times."""
    from mechsyn.statics.barriers import _descend
    from mechsyn.statics.normalize import from_normal, normalized, to_normal

    mn, fr = normalized(model)
    x = to_normal(fr, np.asarray(q, float)[None])[0]
    for _ in range(ESCAPES):
        path, ok = _descend(mn, x, quick=True)
        if not ok:
            return None
        end = path[-1]
        w, V = np.linalg.eigh(derivatives(mn, end[None])[2][0])
        if w[0] > STABLE_REST:
            return from_normal(fr, end[None])[0].tolist()
        v = V[:, 0] if V[:, 0] @ (end - x) >= 0 else -V[:, 0]
        x = end + ESCAPE * v
    return None


def capacities(model: SpringRPRModel, stable: list[tuple[int, np.ndarray]], direction=DOWN) -> list[Capacity]:
    """The payload capacity of each (id, pose) of the stable equilibria of `model`."""
    return [capacity(model, i, q, direction) for i, q in stable]
