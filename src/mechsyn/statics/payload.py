"""Payload capacity: how large a force at the platform COM each stable state carries before it gives way.

Each stable state is followed by natural continuation in the payload's magnitude F (a force F d at the
COM, d a unit direction, on top of the spec's own loads): tangent dq/dF = -H^-1 d(grad V)/dF, Newton
corrector, the step doubled on success and quartered on failure; the first loss of stability is
bisected until the bracket is two adjacent doubles. Near the fold the equilibrium itself is only fixed
to about the square root of round-off, so the capacity is settled to about 1e-9 relative (mirror states
agree to that). Past it the platform snaps: the gradient flow from the last stable pose under
a payload just above the capacity runs to the state it lands in. Theory:
[docs/theory/loads.md](../../docs/theory/loads.md#payload-capacity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from mechsyn.model.geometry import frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import energy_gradient_hessian, equilibrium_near
from mechsyn.statics.normalize import frame_of

DOWN = (0.0, -1.0)
MAX_FACTOR = 10.0  # the search for a capacity goes up to this x k_sum ell (N)
SMALLEST_STEP = 1e-9  # relative to the largest payload searched: below it the bracket is bisected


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
    event: str | None = None  # with `mechsyn branches`: the event where it gives way, LP (a fold) or BP
    ends: str | None = None  # when its branch ends inside the range still stable: why (a collapse, a failure)


def with_payload(model: SpringRPRModel, force: np.ndarray) -> SpringRPRModel:
    """`model` with `force` (2,) (N, world frame) added at the COM (on top of its gravity slot)."""
    forces = np.array(model.forces, float)
    if forces[1, 0] == 0 and forces[1, 1] == 0:
        forces[1, 2:] = model.com
    forces[1, :2] += force
    return replace(model, forces=frozen(forces))


def _stable(model: SpringRPRModel, q: np.ndarray, ell: float) -> bool:
    S = np.diag([1.0, 1.0, 1.0 / ell])
    H = energy_gradient_hessian(model, q)[2]
    w = np.linalg.eigvalsh(S @ H @ S)
    return bool(w[0] > 1e-12 * float(np.max(model.stiffness)))


def _newton(model: SpringRPRModel, q: np.ndarray, ell: float) -> np.ndarray | None:
    k = float(np.max(model.stiffness))
    return equilibrium_near(model, q, maxit=30, step_abs=(1e-15 * ell, 1e-15 * ell, 1e-15), g_tol=1e-10 * k * ell)


def capacity(model: SpringRPRModel, state: int, q0: np.ndarray, direction=DOWN, max_steps: int = 4000) -> Capacity:
    """The payload capacity of the stable equilibrium near q0 of `model` (module docstring)."""
    d = np.asarray(direction, float)
    d = d / math.hypot(*d)
    ell = frame_of(model).ell
    top = MAX_FACTOR * float(np.sum(model.stiffness)) * ell
    out = Capacity(state, [float(v) for v in q0], d.tolist(), top)
    q = _newton(model, np.asarray(q0, float), ell)
    if q is None or not _stable(model, q, ell):
        return out
    jump = 0.05 * ell

    def at(F: float, guess: np.ndarray) -> np.ndarray | None:
        m = with_payload(model, F * d)
        qq = _newton(m, guess, ell)
        if qq is None or np.hypot(*(qq[:2] - guess[:2])) > jump or not _stable(m, qq, ell):
            return None
        return qq

    F, h = 0.0, top / 1000.0
    for _ in range(max_steps):
        if F >= top:
            return out
        step = min(h, top - F)
        m = with_payload(model, F * d)
        H = energy_gradient_hessian(m, q)[2]
        # grad V is linear in F: d(grad V)/dF is what one more unit of payload adds to the core's gradient
        dgrad = energy_gradient_hessian(with_payload(m, d), q)[1] - energy_gradient_hessian(m, q)[1]
        try:
            guess = q - step * np.linalg.solve(H, dgrad)
        except np.linalg.LinAlgError:
            guess = q
        nxt = at(F + step, guess)
        if nxt is not None:
            F, q, h = F + step, nxt, 2 * step
            continue
        if step > SMALLEST_STEP * top:
            h = step / 4
            continue
        lo, hi, qlo = F, F + step, q
        for _ in range(200):  # bisect to round-off in F
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            qm = at(mid, qlo)
            if qm is None:
                hi = mid
            else:
                lo, qlo = mid, qm
        return replace(out, capacity=lo, fold_pose=qlo.tolist(), snaps_to=_snap(model, d, hi, qlo))
    return out


def _snap(model: SpringRPRModel, d: np.ndarray, F: float, q: np.ndarray) -> list[float] | None:
    """Where the gradient flow from q under the payload F (1 + 1e-6) comes to rest."""
    return rest_from(with_payload(model, F * (1 + 1e-6) * d), q)


def rest_from(model: SpringRPRModel, q: np.ndarray) -> list[float] | None:
    """Where the gradient flow of `model` from the pose q comes to rest (m, m, rad), or None when the descent
    finds no rest."""
    from mechsyn.statics.barriers import _descend
    from mechsyn.statics.normalize import from_normal, normalized, to_normal

    mn, fr = normalized(model)
    path, ok = _descend(mn, to_normal(fr, np.asarray(q, float)[None])[0], quick=True)
    if not ok:
        return None
    return from_normal(fr, path[-1:])[0].tolist()


def capacities(model: SpringRPRModel, stable: list[tuple[int, np.ndarray]], direction=DOWN) -> list[Capacity]:
    """The payload capacity of each (id, pose) of the stable equilibria of `model`."""
    return [capacity(model, i, q, direction) for i, q in stable]
