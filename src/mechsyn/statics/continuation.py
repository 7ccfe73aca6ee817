"""Continuation of equilibria in one parameter: the problem both drivers follow (`Problem`: `Varied` by a
`Parameter`, a `Homotopy`), their step control (`Steps`), and the natural driver (`natural`) with the
continuations on it; the pseudo-arclength tracer is `mechsyn.statics.branches.Tracer`. SI units.
Theory: [theory/branches.md](../../../docs/theory/branches.md#one-problem-two-drivers).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from enum import Enum
from typing import Any, Protocol

import numpy as np

from mechsyn.model.geometry import frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics import symmetry
from mechsyn.statics.energy import derivatives, energy_gradient_hessian, equilibrium_near, leg_angle
from mechsyn.statics.energy import length_derivatives
from mechsyn.statics.normalize import frame_of

# the test an equilibrium of the design passes to stay on the followed branch (e.g. stable)
Keeps = Callable[[SpringRPRModel, np.ndarray], bool]


def torque_terms(model: SpringRPRModel, q: np.ndarray, i: int) -> tuple[float, np.ndarray, np.ndarray]:
    """(theta_i, grad theta_i, hess theta_i) of leg i's absolute angle at pose q."""
    th, g, H = leg_angle(model, np.asarray(q, float)[None], i)
    return float(th[0]), g[0], H[0]


@dataclass(frozen=True)
class Parameter:
    """What varies: a torque at one base joint, or one value (or a shared spring value) of the model."""

    name: str  # "torque A1" or the field path
    kind: str  # "torque", "stiffness", "free_length", "base", "platform", "load"
    index: tuple  # torque: (leg,); springs: legs changed; anchors: (anchor, coordinate); load: (component 0 x, 1 y,
    # 2 the moment; then slot 0 the payload force, 1 gravity)
    nominal: float
    unit: str
    point: tuple[float, float] = (0.0, 0.0)  # a load force's platform point (m, platform frame)
    mass: float = 1.0  # gravity: the platform mass its value multiplies (kg)

    def keeps(self, mirror: symmetry.Mirror) -> bool:
        """The parameter keeps `mirror`: a spring value of all legs or of the leg on it, or a force component
        along the base mirror line acting at a point of the platform mirror line."""
        if self.kind == "load":
            if self.index[0] == 2:  # a moment changes sign under a reflection
                return False
            return symmetry.keeps_force(mirror, np.eye(2)[self.index[0]], np.asarray(self.point))
        return self.kind in ("stiffness", "free_length") and self.index in ((0, 1, 2), (mirror.leg,))

    @property
    def force(self) -> bool:
        """A force or gravity component (the payload continuations, which have a capacity table)."""
        return self.kind == "load" and self.index[0] < 2

    @property
    def slot(self) -> int:
        """A load force's row in the model's forces: 0 the payload, 1 the weight."""
        return self.index[1] if len(self.index) > 1 else 0

    def model_at(self, model: SpringRPRModel, p: float) -> SpringRPRModel:
        if self.kind == "torque":
            return model
        if self.kind == "load":
            if self.index[0] == 2:
                return replace(model, moment=float(p))
            forces = np.array(model.forces, float)
            forces[self.slot, self.index[0]] = p * (self.mass if self.slot == 1 else 1.0)
            forces[self.slot, 2:] = self.point
            return replace(model, forces=frozen(forces))
        if self.kind in ("stiffness", "free_length"):
            arr = np.array(getattr(model, self.kind), float)
            arr[list(self.index)] = p
            changed: dict[str, Any] = {self.kind: frozen(arr)}
            return replace(model, **changed)
        arr = np.array(model.base if self.kind == "base" else model.platform, float)
        arr[self.index] = p
        return model.with_anchors(**{self.kind: arr})

    def fgh(self, model: SpringRPRModel, q: np.ndarray, p: float) -> tuple[Any, np.ndarray, np.ndarray]:
        """(V, F = grad V, H) of the parametrised potential."""
        if self.kind == "torque":
            return derivatives(model, q, torque_leg=self.index[0], torque=p)
        return derivatives(self.model_at(model, p), q)

    def everything(self, model: SpringRPRModel, q: np.ndarray, p: float, scale: float):
        """(V, F, H, dF/dp) in one pass: torques by the core's torque element, stiffnesses and free lengths by
        the springs' length derivatives, anchors by central differences."""
        if self.kind == "torque":
            V, g, H = derivatives(model, q, torque_leg=self.index[0], torque=p)
            return float(V), g, H, -torque_terms(model, q, self.index[0])[1]
        if self.kind in ("stiffness", "free_length"):
            m = self.model_at(model, p)
            V, g, H = derivatives(m, q)
            return float(V), g, H, self._spring_dF(m, q)
        V, g, H = self.fgh(model, q, p)
        if self.kind == "load":  # its difference quotient starts from this F
            return V, g, H, self._load_dF(model, q, p, max(1.0, abs(p)), g)
        return V, g, H, self.dF(model, q, p, scale)

    def _load_dF(
        self, model: SpringRPRModel, q: np.ndarray, p: float, h: float, F: np.ndarray | None = None
    ) -> np.ndarray:
        """dF/dp of a load: grad V is linear in it, so (F(p + h) - F(p)) / h is exact up to round-off (the
        springs' terms are the same bits in both); `F`, when given, is F(p)."""
        if F is None:
            F = self.fgh(model, q, p)[1]
        return (self.fgh(model, q, p + h)[1] - F) / h

    def _spring_dF(self, m: SpringRPRModel, q: np.ndarray) -> np.ndarray:
        """dF/dp for a stiffness (e_i dl_i/dq) or a free length (-k_i dl_i/dq), summed over the legs it sets."""
        t, dl, _ = length_derivatives(m, q)
        out = np.zeros(3)
        for i in self.index:
            out += t.e[i] * dl[i] if self.kind == "stiffness" else -m.stiffness[i] * dl[i]
        return out

    def dF(self, model: SpringRPRModel, q: np.ndarray, p: float, scale: float) -> np.ndarray:
        """dF/dp at (q, p)."""
        if self.kind == "torque":
            return -torque_terms(model, q, self.index[0])[1]
        if self.kind in ("stiffness", "free_length"):
            return self._spring_dF(self.model_at(model, p), q)
        if self.kind == "load":
            return self._load_dF(model, q, p, max(1.0, abs(p)))
        h = 1e-6 * scale
        return (self.fgh(model, q, p + h)[1] - self.fgh(model, q, p - h)[1]) / (2 * h)


def _newton(model: SpringRPRModel, q: np.ndarray, scale: float, iters: int = 30) -> np.ndarray | None:
    """The equilibrium near q (steps below 1e-15 of `scale` in t and 1e-15 rad, or grad V below 1e-10 of
    k_max scale), or None."""
    return equilibrium_near(
        model,
        q,
        maxit=iters,
        step_abs=(1e-15 * scale, 1e-15 * scale, 1e-15),
        g_tol=1e-10 * float(np.max(model.stiffness)) * scale,
    )


def _min_eig(model: SpringRPRModel, q: np.ndarray, ell: float) -> float:
    H = energy_gradient_hessian(model, q)[2]
    S = np.diag([1.0, 1.0, 1.0 / ell])
    return float(np.linalg.eigvalsh(S @ H @ S)[0])


# --- the driver -----------------------------------------------------------------------------------------


class Problem(Protocol):
    """A one-parameter family of equilibrium problems grad V(q; p) = 0, what both drivers follow: the design at
    the parameter value p (`model_at`), (V, grad V, hess V) at (p, q) (`derivatives`), d(grad V)/dp there
    (`slope`), and the length `ell` (m) that scales their tolerances and steps."""

    @property
    def ell(self) -> float: ...

    def model_at(self, p: float) -> SpringRPRModel: ...

    def slope(self, p: float, q: np.ndarray) -> np.ndarray: ...

    def derivatives(self, p: float, q: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]: ...


@dataclass(frozen=True)
class Varied:
    """The problem of `model` with the `Parameter` `par` set to p (a torque is no model field: `model_at` is then
    the model itself, and `derivatives` adds the torque's term)."""

    model: SpringRPRModel
    par: Parameter
    ell: float

    def model_at(self, p: float) -> SpringRPRModel:
        return self.par.model_at(self.model, p)

    def slope(self, p: float, q: np.ndarray) -> np.ndarray:
        return self.par.dF(self.model, q, p, self.ell)

    def derivatives(self, p: float, q: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        """(V, grad V, hess V) at (q, p), the torque's term included."""
        return self.par.fgh(self.model, q, p)

    def everything(self, p: float, q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        """(V, grad V, hess V, d(grad V)/dp) at (q, p) in one pass."""
        return self.par.everything(self.model, q, p, self.ell)


@dataclass(frozen=True)
class Steps:
    """The step control: the first step (signed, towards the end), the factor a step grows by after a success
    (a failure quarters it), the smallest step tried before the loss is bracketed (`bisect`: bisected to
    round-off) or the continuation fails, and a budget of steps."""

    first: float
    grow: float
    min_step: float
    bisect: bool = True
    max_steps: int = 2000
    max_step: float = math.inf


# the pseudo-arclength tracer's steps, in the scaled arclength: first 0.02, grown by 1.4 after an easy correction
# (up to 0.05), halved down to 1e-7 on a refused one; at most MAX_POINTS a direction
MAX_POINTS = 4000
ARCLENGTH = Steps(0.02, 1.4, 1e-7, bisect=False, max_steps=MAX_POINTS, max_step=0.05)


# --- the result both drivers return ----------------------------------------------------------------


@dataclass
class Point:
    """One equilibrium of a branch: the parameter value p, the pose q (m, m, rad), the unit tangent in the
    scaled coordinates Y = (x / ell, y / ell, phi, p / P) pointing the way the branch was followed, and the
    Hessian's eigenvalues (ascending, SI)."""

    p: float
    q: np.ndarray
    tangent: np.ndarray
    eig: np.ndarray


@dataclass(frozen=True)
class Event:
    """A singular point on a branch: a fold (LP), a branch point (BP), or a spring through zero length (NS)."""

    kind: str  # "LP", "BP" or "NS"
    p: float
    q: np.ndarray
    branch: int
    residual: float
    test: float  # |v . dF/dp| in scaled units, v the unit null vector of the Hessian: 0 at a BP
    bound: float  # the round-off bound of `test`
    mirror: int | None = None  # the leg on the mirror line of the pitchfork this event is (or unfolds)
    asymmetry: float | None = None  # that mirror's asymmetry of the geometry (dimensionless)
    multiplicity: int = 1  # Hessian eigenvalues through zero at the event (2: a double zero, rank <= 2)
    collapse: int | None = None  # NS events: the spring (0-based) that reaches zero length there
    crossing: int | None = None  # a BP found where another traced branch (its id) crosses this one


class End(str, Enum):
    """Why a continuation stopped, in the words a branch's `end` gives."""

    REACHED = "reached the end value"
    LEFT = "left the parameter range"
    LOST = "stopped passing its test"
    START = "the start fails its test"
    FAILED = "the corrector failed (the branch could not be continued)"
    DEGENERATE = "a degenerate point (the branch cannot be continued: a continuum of equilibria?)"
    COLLAPSE = "a spring collapses (zero length)"
    CLOSED = "closed on itself (a loop)"
    JOINED = "joins a branch traced before"
    BUDGET = "point limit"
    NUMERICAL = "a numerical failure (singular or non-finite Jacobian)"


@dataclass(frozen=True)
class Stop:
    """Where one direction of a continuation stopped, and why; `spring` (0-based) for a collapse."""

    end: End
    spring: int | None = None

    def __str__(self) -> str:
        if self.end is End.COLLAPSE and self.spring is not None:
            return f"spring {self.spring + 1} collapses (zero length)"
        return self.end.value


@dataclass
class Branch:
    """A followed branch, the result of both drivers: its points in order and why its ends stopped (`stops`:
    one for a single direction, the backward then the forward one for a branch traced both ways). A natural
    continuation that lost its test also gives the first value past the loss (`beyond`, bisected to adjacent
    doubles) and the singular point there, labelled LP or BP with the tracer's fold test (`event`)."""

    points: list[Point] = field(default_factory=list)
    stops: tuple[Stop, ...] = ()
    beyond: float | None = None
    event: Event | None = None

    @property
    def stop(self) -> Stop:
        """The last stop: the forward direction's."""
        return self.stops[-1]

    @property
    def closed(self) -> bool:
        return bool(self.stops) and self.stops[-1].end is End.CLOSED

    @property
    def collapse(self) -> int | None:
        """The spring (0-based) whose collapse ended the forward direction, or None."""
        return self.stops[-1].spring if self.stops and self.stops[-1].end is End.COLLAPSE else None

    @property
    def end(self) -> str:
        """Why the branch ends, in words ("; " between the backward and the forward direction)."""
        return "; ".join(str(s) for s in self.stops)


# --- the events, in the scaled coordinates both drivers share --------------------------------------------


class Scaled:
    """A `Problem` in the scaled coordinates Y = y / S, y = (x, y, phi, p), S = (ell, ell, 1 rad, P), with
    grad V divided by `fscale` = (k ell, k ell, k ell^2) (k_ref the reference stiffness, N/m): where the
    events are located and labelled, with their round-off bounds."""

    def __init__(self, problem: Problem, P: float, k_ref: float):
        self.problem = problem
        self.ell = problem.ell
        self.k_ref = k_ref
        self.P = P if P > 0 else 1.0
        self.S = np.array([self.ell, self.ell, 1.0, self.P])
        self.fscale = np.array([k_ref * self.ell, k_ref * self.ell, k_ref * self.ell**2])
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}

    def _gradient(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(grad V, hess V, d(grad V)/dp) at y, SI."""
        _, g, H = self.problem.derivatives(y[3], y[:3])
        return g, H, self.problem.slope(y[3], y[:3])

    def _eval(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F scaled, J = dF/dY scaled (3, 4), H) at y, remembered for the last few points (a corrector, a
        tangent, a point's data and an event's label all ask for the same ones)."""
        key = y.tobytes()
        hit = self._cache.get(key)
        if hit is None:
            g, H, dp = self._gradient(y)
            hit = (g / self.fscale, np.column_stack([H, dp]) * self.S[None, :] / self.fscale[:, None], H)
            if len(self._cache) > 16:
                self._cache.clear()
            self._cache[key] = hit
        return hit

    def F(self, y: np.ndarray) -> np.ndarray:
        return self._eval(y)[0]

    def J(self, y: np.ndarray) -> np.ndarray:
        """dF/dY (3, 4) in scaled units."""
        return self._eval(y)[1]

    def refine_fold(self, y: np.ndarray) -> tuple[np.ndarray, float]:
        """Newton on (F = 0, H v = 0, v.v = 1) from (q, p) = y; ((q, p), residual)."""
        _, _, H = self.problem.derivatives(y[3], y[:3])
        w, V = np.linalg.eigh(H / self.fscale[:, None] * np.array([self.ell, self.ell, 1.0]))
        v = V[:, np.argmin(np.abs(w))]
        x = np.concatenate([y[:3] / self.S[:3], v, [y[3] / self.P]])

        def G(x):
            q = x[:3] * self.S[:3]
            p = x[6] * self.P
            _, g, H = self.problem.derivatives(p, q)
            Hs = H * self.S[None, :3] / self.fscale[:, None]
            return np.concatenate([g / self.fscale, Hs @ x[3:6], [x[3:6] @ x[3:6] - 1.0]])

        for _ in range(40):
            r = G(x)
            if np.max(np.abs(r)) < 1e-14:
                break
            Jx = np.empty((7, 7))
            for c in range(7):
                e = np.zeros(7)
                e[c] = 1e-7
                Jx[:, c] = (G(x + e) - G(x - e)) / 2e-7
            try:
                x = x - np.linalg.solve(Jx, r)
            except np.linalg.LinAlgError:
                break
        res = float(np.max(np.abs(G(x))))
        return np.append(x[:3] * self.S[:3], x[6] * self.P), res


# The fold test |v . dF/dp| (scaled, v the unit null vector of the Hessian) is decided against this multiple of
# eps times the scale of [F_q F_p]: below it the event is a branch point to round-off.
FOLD_TEST_ULPS = 64


def fold_bound(J: np.ndarray) -> float:
    """The round-off bound of the fold test at the scaled Jacobian J (3, 4)."""
    return FOLD_TEST_ULPS * float(np.finfo(float).eps) * max(1.0, float(np.linalg.norm(J, 2)))


def _fold_test(J: np.ndarray) -> tuple[float, np.ndarray]:
    """(|v . dF/dp|, v) at the scaled Jacobian J (3, 4), v the unit eigenvector of the scaled Hessian J[:, :3]
    (symmetric) whose eigenvalue is nearest zero."""
    lam, W = np.linalg.eigh(J[:, :3])
    w = W[:, int(np.argmin(np.abs(lam)))]
    return float(abs(w @ J[:, 3])), w


def classified(view: Scaled, y: np.ndarray, residual: float, bid: int, mirrors: Sequence[symmetry.Mirror]) -> Event:
    """The event at the singular point y = (q, p), labelled with a stated margin (theory: branches.md).

    - the fold test |v . dF/dp| within its round-off bound: a branch point;
    - else, when y and v are mirror-symmetric and antisymmetric under a near-symmetry of the geometry (to
      within what its asymmetry delta can unfold, ~ delta^(1/3) by the imperfect pitchfork's normal form):
      a branch point when the geometry is symmetric to round-off (`symmetry.ROUNDOFF_ASYMMETRY`), otherwise
      the fold that pitchfork unfolds into (refined as a fold), marked with the mirror and its asymmetry;
    - else a fold."""
    J = view.J(y)
    test, w = _fold_test(J)
    bound = fold_bound(J)
    if test <= bound:
        return Event("BP", float(y[3]), y[:3].copy(), bid, residual, test, bound)
    S3 = view.S[:3]
    for m in mirrors:
        tol = min(0.05, 20.0 * max(m.asymmetry, symmetry.ROUNDOFF_ASYMMETRY) ** (1.0 / 3.0))
        dq = (m.pose(y[:3]) - y[:3]) / S3
        dq[2] = math.remainder(dq[2], 2 * math.pi)
        anti = np.linalg.norm((m.jacobian(y[:3]) * S3[None, :] / S3[:, None]) @ w + w)
        if np.linalg.norm(dq) > tol or anti > tol:
            continue
        if m.asymmetry <= symmetry.ROUNDOFF_ASYMMETRY:
            return Event("BP", float(y[3]), y[:3].copy(), bid, residual, test, bound, m.leg, m.asymmetry)
        yf, res = view.refine_fold(y)
        if np.linalg.norm((yf - y) / view.S) > tol:  # Newton left the neighbourhood: keep the point found
            yf, res = y, residual
        tf = _fold_test(view.J(yf))[0]
        return Event("LP", float(yf[3]), yf[:3].copy(), bid, res, tf, bound, m.leg, m.asymmetry)
    return Event("LP", float(y[3]), y[:3].copy(), bid, residual, test, bound)


def double_zero(view: Scaled, y: np.ndarray, residual: float, bid: int) -> Event:
    """The branch point at y = (q, p) where two Hessian eigenvalues pass through zero at once (a symmetry's
    double eigenvalue: no fold, and det [J; t] keeps its sign): rank [F_q F_p] <= 2 there, a branch point
    whatever dF/dp is. Its test is the second smallest |eigenvalue| of the scaled Hessian."""
    J = view.J(y)
    lam = np.linalg.eigvalsh(J[:, :3])
    return Event(
        "BP", float(y[3]), y[:3].copy(), bid, residual, float(np.sort(np.abs(lam))[1]), fold_bound(J), multiplicity=2
    )


# --- the natural driver ---------------------------------------------------------------------------------


def natural(
    problem: Problem,
    keeps: Keeps,
    p0: float,
    end: float,
    q0: np.ndarray,
    steps: Steps,
    mirrors: Sequence[symmetry.Mirror] = (),
) -> Branch:
    """Natural-parameter continuation of the equilibrium near q0 from p0 towards `end`, while it passes the test
    `keeps` (e.g. stable; a parameter that is a model field, not a torque).

    The tangent dq/dp = -H^-1 d(grad V)/dp predicts, Newton corrects, and a step is refused when Newton fails,
    the pose jumps more than 0.05 ell or the test fails (see `Steps` for the step control). The result's
    stop is `End.REACHED` (its last point at `end`), `End.LOST` (the test fails past its last point; `beyond`
    and `event` set when bisecting; the event is labelled with the geometry's `mirrors` that the parameter
    keeps), `End.START` (no points: the start fails the test), `End.FAILED` (steps below the smallest,
    without bisecting) or `End.BUDGET`."""
    ell = problem.ell
    model = problem.model_at(p0)  # the design at the current value p, built once a value
    q = _newton(model, np.asarray(q0, float), ell)
    if q is None or not keeps(model, q):
        return Branch([], (Stop(End.START),))
    jump = 0.05 * ell
    view = Scaled(problem, abs(end - p0), frame_of(model).k_ref)
    way = 1.0 if end >= p0 else -1.0

    def point(p: float, m: SpringRPRModel, q: np.ndarray) -> tuple[Point, np.ndarray | None]:
        """The branch's point at (p, q) and dq/dp there (None where the Hessian is singular)."""
        H = energy_gradient_hessian(m, q)[2]
        try:
            dq = -np.linalg.solve(H, problem.slope(p, q))
            t = np.append(dq, 1.0) / view.S
        except np.linalg.LinAlgError:
            dq, t = None, np.array([0.0, 0.0, 0.0, 1.0])
        return Point(p, q, way * t / np.linalg.norm(t), np.linalg.eigvalsh(H)), dq

    def at(value: float, guess: np.ndarray) -> tuple[SpringRPRModel, np.ndarray] | None:
        m = problem.model_at(value)
        qq = _newton(m, guess, ell)
        if qq is None or np.hypot(*(qq[:2] - guess[:2])) > jump or not keeps(m, qq):
            return None
        return m, qq

    first, dq = point(p0, model, q)
    out = Branch([first])
    p, h = p0, steps.first
    for _ in range(steps.max_steps):
        if (end - p) * np.sign(h) <= 0:
            out.stops = (Stop(End.REACHED),)
            return out
        step = h if abs(h) < abs(end - p) else end - p
        guess = q if dq is None else q + step * dq  # no predictor at a singular Hessian: the corrector starts at q
        nxt = at(p + step, guess)
        if nxt is not None:
            p, (model, q), h = p + step, nxt, steps.grow * step
            pt, dq = point(p, model, q)
            out.points.append(pt)
            continue
        if abs(step) > steps.min_step:
            h = step / 4
            continue
        if not steps.bisect:
            out.stops = (Stop(End.FAILED),)
            return out
        lo, hi, qlo, mlo = p, p + step, q, model  # passes at lo, not at hi: bisect to round-off
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            found = at(mid, qlo)  # no predictor: H is nearly singular here
            if found is None:
                hi = mid
            else:
                lo, (mlo, qlo) = mid, found
        if lo != p:
            out.points.append(point(lo, mlo, qlo)[0])
        last = out.points[-1]
        y = np.append(qlo, lo)
        out.stops, out.beyond = (Stop(End.LOST),), hi
        residual = float(np.max(np.abs(view.F(y))))
        # the same branch a step past the loss (the first value that failed, far enough from it that the
        # eigenvalues' signs are not round-off), when it goes on there (not at a fold)
        mhi = problem.model_at(p + step)
        past = _newton(mhi, qlo, ell)
        turned = 0  # how many eigenvalues went through zero, when the branch goes on
        if past is not None and np.hypot(*(past[:2] - qlo[:2])) <= 1e-3 * ell:
            index = int(np.sum(np.linalg.eigvalsh(energy_gradient_hessian(mhi, past)[2]) < 0))
            turned = abs(index - int(np.sum(last.eig < 0)))
        if turned == 2:
            out.event = double_zero(view, y, residual, 0)
        else:
            out.event = classified(view, y, residual, 0, mirrors)
        return out
    out.stops = (Stop(End.BUDGET),)
    return out


# --- the three continuations --------------------------------------------------------------------------


@dataclass(frozen=True)
class Loss:
    """Where a stable equilibrium stops being stable as one parameter moves: the value (the parameter's unit)
    and the singular point there (`event`: LP, the state folds away; BP, a branch point, where it turns
    unstable and other branches cross it), or no event when the state is not stable to start with."""

    value: float
    event: Event | None = None


def stability_limit(
    model: SpringRPRModel,
    q0: np.ndarray,
    par: Parameter,
    target: float,
    ell: float,
    mirrors: Sequence[symmetry.Mirror] | None = None,
    max_steps: int = 2000,
) -> Loss | None:
    """The value of the model field `par` nearest its nominal one, towards the value `target`, at which the
    stable equilibrium near q0 stops being stable, with the event there (labelled with those of the model's
    `mirrors` that `par` keeps; `symmetry.mirrors(model)` when None); None when it stays stable up to
    `target`."""
    p0 = par.nominal
    scale = ell if par.kind in ("base", "platform") else abs(p0)  # the smallest step before bisection: 1e-6 of it
    problem = Varied(model, par, ell)
    stable = lambda m, q: _min_eig(m, q, ell) > 0
    kept = [m for m in (symmetry.mirrors(model) if mirrors is None else mirrors) if par.keeps(m)]
    steps = Steps((target - p0) / 50.0, 1.5, 1e-6 * scale, True, max_steps)
    out = natural(problem, stable, p0, target, q0, steps, kept)
    if out.stop.end is End.START:
        return Loss(p0)
    if out.stop.end is End.LOST:
        assert out.beyond is not None
        return Loss(0.5 * (out.points[-1].p + out.beyond), out.event)
    return None


def _between(model: SpringRPRModel, other: SpringRPRModel, s: float) -> SpringRPRModel:
    """The design a fraction s of the way from `model` to `other`: every spring parameter, anchor coordinate and
    load (the forces with their points, the moment) linearly, and so the COM."""
    mix: dict[str, Any] = {
        name: frozen((1 - s) * np.asarray(getattr(model, name), float) + s * np.asarray(getattr(other, name), float))
        for name in ("base", "platform", "stiffness", "free_length", "com", "forces")
    }
    return replace(model, moment=(1 - s) * model.moment + s * other.moment, **mix)


@dataclass(frozen=True)
class Homotopy:
    """The design a fraction s of the way from `model` to `other` (`_between`), as a continuation problem;
    d(grad V)/ds by a central difference in s."""

    model: SpringRPRModel
    other: SpringRPRModel
    ell: float

    def model_at(self, s: float) -> SpringRPRModel:
        return self.other if s >= 1.0 else _between(self.model, self.other, s)

    def derivatives(self, s: float, q: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray]:
        return derivatives(self.model_at(s), q)

    def slope(self, s: float, q: np.ndarray) -> np.ndarray:
        d = 1e-6
        up = energy_gradient_hessian(_between(self.model, self.other, s + d), q)[1]
        down = energy_gradient_hessian(_between(self.model, self.other, s - d), q)[1]
        return (up - down) / (2 * d)


def _index(model: SpringRPRModel, q: np.ndarray, ell: float) -> int:
    """The number of negative eigenvalues of S H S at q, or -1 when one is within 1e-9 k_max of zero (not
    decided)."""
    H = energy_gradient_hessian(model, q)[2]
    S = np.diag([1.0, 1.0, 1.0 / ell])
    w = np.linalg.eigvalsh(S @ H @ S)
    if np.any(np.abs(w) <= 1e-9 * float(np.max(model.stiffness))):
        return -1
    return int(np.sum(w < 0))


def follow(
    model: SpringRPRModel, other: SpringRPRModel, q0: np.ndarray, ell: float, index: int = 0, min_step: float = 1e-4
) -> np.ndarray | None:
    """The equilibrium of Morse index `index` (0: a stable state, 1: a saddle) near q0 of `model`, followed
    while the design moves linearly to `other`: its pose in `other` (m, m, rad), or None when on the way it
    changes index (a fold or branch point) or jumps (more than 0.05 ell in one step down to `min_step`).

    Natural continuation (`natural`) in the fraction s, d(grad V)/ds by a central difference in s; the step
    doubles on success and quarters on failure."""

    problem = Homotopy(model, other, ell)
    keeps = lambda m, q: _index(m, q, ell) == index
    out = natural(problem, keeps, 0.0, 1.0, q0, Steps(1.0, 2.0, 4 * min_step, bisect=False, max_steps=100_000))
    return out.points[-1].q if out.stop.end is End.REACHED else None
