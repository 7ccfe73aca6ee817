"""Energy barriers between the stable equilibria: steepest-descent paths from every index-1 saddle.
Theory: [theory/barriers.md](../../../docs/theory/barriers.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import packed
from mechsyn.statics.normalize import Frame, from_normal, normalized, to_normal, wrap

START = 1e-5  # first step off the saddle, along its unstable eigenvector (normalised units)
REST = 1e-10  # the descent ends where the normalised gradient is this small
MATCH = 1e-4  # an end this close (normalised) to a stable equilibrium of the set is that equilibrium
MAX_TIME = 1e6  # normalised descent time, at most
MAX_STEPS = 200_000  # accepted steps of one descent, at most (an accurate one takes about 10^4)
PATH_POINTS = 201  # points of a reported path, evenly spaced along it
# the quick descent (connectivity alone, for an optimiser): looser tolerances, stopped at this normalised
# gradient, its end then taken to the minimum by Newton
QUICK_REST = 1e-6


@dataclass(frozen=True)
class Connection:
    """One stable state's way over one saddle: `barrier` (J) = E(saddle) - E(from); `path_length` (m, phi
    counted as ell phi, ell the frame length) of the whole path from `from` over the saddle to `to`."""

    from_: int = field(metadata={"json": "from"})
    to: int
    saddle: int
    barrier: float
    path_length: float


@dataclass(frozen=True)
class Saddle:
    """An index-1 saddle of the landscape: the two stable states it joins, or why its descents did not end at
    two (`reason`; `reaches`: the state the other descent did end at)."""

    saddle: int
    energy: float  # J
    joins: list[int] | None = None
    reason: str | None = None
    reaches: list[int] | None = None


@dataclass(frozen=True)
class Landscape:
    """The graph of minima and index-1 saddles. `saddles`: {"saddle", "energy" (J), "joins" [a, b]}, and
    "reason" when a descent did not end at a stable equilibrium of the set (then no connection is drawn;
    "reaches" [a] names the state the other descent did end at);
    `barriers`: every (stable state, saddle) connection; `lowest`: per stable state its lowest connection
    (absent when no saddle joins it to another state); `paths`: saddle id -> poses (m, m, rad) from the
    first state joined, over the saddle, to the second."""

    saddles: list[Saddle]
    barriers: list[Connection]
    lowest: list[Connection]
    paths: dict[str, list[list[float]]]


def flow(mn: SpringRPRModel, q0: np.ndarray, rtol: float, atol: float, stop: float) -> tuple[np.ndarray, bool]:
    """The gradient flow q' = -grad V of a normalised model from q0, by the core's Rosenbrock method.

    Parameters
    ----------
    mn : SpringRPRModel
        A normalised model (`normalize.normalized`): lengths in ell, stiffnesses in k_ref.
    q0 : ndarray, shape (3,)
        The normalised start pose.
    rtol, atol : float
        The integrator's relative and absolute (normalised) tolerances.
    stop : float
        The flow ends where the normalised gradient's largest component is below this.

    Returns
    -------
    path : ndarray, shape (n, 3)
        The normalised poses of the accepted steps, q0 first.
    rested : bool
        Whether it came to rest: False when a spring went through zero length (where V is not smooth), the step
        fell to round-off or MAX_TIME or MAX_STEPS ran out."""
    q = np.ascontiguousarray(q0, dtype=float)
    _, path, status, _ = _core.descend(packed(mn), q, rtol, atol, stop, MAX_TIME, MAX_STEPS)
    return path, status == 1


def _descend(mn: SpringRPRModel, q0: np.ndarray, quick: bool = False) -> tuple[np.ndarray, bool]:
    """Normalised poses along the gradient flow q' = -grad V from q0, until the gradient is below REST or
    the flow stops (a spring through zero length, where V is not smooth); whether it came to rest.

    `quick`: looser tolerances, stopped at QUICK_REST where the Hessian is positive definite (inside a
    minimum's convex basin, else on down to REST), then Newton to the minimum (the path's last point)."""
    from mechsyn.statics.energy import derivatives, equilibrium_near, gradient

    rtol, atol = (1e-5, 1e-8) if quick else (1e-10, 1e-13)
    pieces: list[np.ndarray] = []
    q, ok = np.asarray(q0, float), False
    # each level below the start's own gradient (a shallow saddle's is small), so the flow must cross it
    g0 = float(np.max(np.abs(gradient(mn, q[None])[0])))
    for stop in (QUICK_REST, REST) if quick else (REST,):
        path, ok = flow(mn, q, rtol, atol, min(stop, 1e-3 * g0))
        pieces.append(path if not pieces else path[1:])
        q = path[-1]
        if not ok:
            break
        if quick and np.linalg.eigvalsh(derivatives(mn, q[None])[2][0])[0] > 0:
            end = equilibrium_near(mn, q, maxit=30, step_abs=(1e-15, 1e-15, 1e-15), g_tol=1e-12)
            ok = end is not None
            if end is not None:
                pieces.append(end[None])
            break
    return np.vstack(pieces), ok


def _length(fr: Frame, qn: np.ndarray) -> float:
    """Length (m) of a normalised path, phi counted as ell phi."""
    d = np.diff(qn, axis=0)
    return float(fr.ell * np.sum(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2 + d[:, 2] ** 2)))


def _resample(qn: np.ndarray, n: int = PATH_POINTS) -> np.ndarray:
    """n points evenly spaced in arclength along the polyline qn (its ends kept)."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(qn, axis=0), axis=1))])
    if s[-1] == 0 or len(qn) <= n:
        return qn
    at = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(at, s, qn[:, c]) for c in range(3)])


def landscape(model: SpringRPRModel, equilibria: list, quick: bool = False) -> Landscape:
    """The barriers of the complete set `equilibria` (records with id, pose, energy, stable, index,
    degenerate) of `model` (SI). `quick`: the connections and barriers alone, from quicker descents (an
    optimiser's); no paths, path lengths approximate."""
    from mechsyn.statics.energy import hessian

    mn, fr = normalized(model)
    poses = np.array([e.pose.array.tolist() for e in equilibria]).reshape(-1, 3)
    qn = to_normal(fr, poses)
    stable = [k for k, e in enumerate(equilibria) if e.stable and not e.degenerate]
    saddles: list[Saddle] = []
    connections: list[Connection] = []
    paths: dict[str, list[list[float]]] = {}
    for k, e in enumerate(equilibria):
        if e.degenerate or e.stable or e.index != 1:
            continue
        H = hessian(mn, qn[k][None])[0]
        w, V = np.linalg.eigh(H)
        v = V[:, 0] * (1 if V[np.argmax(np.abs(V[:, 0])), 0] > 0 else -1)  # a fixed sign: the same runs
        ends: list[int | None] = []
        halves: list[np.ndarray] = []
        reason = None
        for sign in (1.0, -1.0):
            path, ok = _descend(mn, qn[k] + sign * START * v, quick)
            end = path[-1]
            d = [math.hypot(*(end[:2] - qn[j][:2])) + abs(float(wrap(end[2] - qn[j][2]))) for j in stable]
            j = int(np.argmin(d)) if d else -1
            if not ok or j < 0 or d[j] > MATCH:
                reason = (
                    "the descent reached a spring at zero length or did not come to rest"
                    if not ok
                    else "the descent ended away from every stable equilibrium of the set"
                )
                ends.append(None)
            else:
                ends.append(stable[j])
            halves.append(np.vstack([qn[k], path]))
        if reason is None:
            a, b = ends
            assert a is not None and b is not None
            whole = np.vstack([halves[0][::-1], halves[1][1:]])  # from a, over the saddle, to b
            whole[:, 2] = np.unwrap(whole[:, 2])
            length = _length(fr, whole)
            if not quick:
                paths[str(e.id)] = from_normal(fr, _resample(whole)).tolist()
            if a != b:
                for m, n in ((a, b), (b, a)):
                    connections.append(
                        Connection(equilibria[m].id, equilibria[n].id, e.id, e.energy - equilibria[m].energy, length)
                    )
            doc = Saddle(e.id, e.energy, joins=[equilibria[a].id, equilibria[b].id])
        else:
            # the other side's state is unknown: still a way out of this one's basin
            reached = sorted({equilibria[a].id for a in ends if a is not None})
            doc = Saddle(e.id, e.energy, reason=reason, reaches=reached or None)
        saddles.append(doc)
    lowest = []
    for m in stable:
        mine = [c for c in connections if c.from_ == equilibria[m].id]
        if mine:
            lowest.append(min(mine, key=lambda c: (c.barrier, c.saddle)))
    return Landscape(saddles, connections, lowest, paths)
