"""Continuation of equilibria in one parameter: the problem both drivers follow (`Problem`: `Varied` by a
`Parameter`, a `Homotopy`), their step control (`Steps`), and the natural driver (`natural`) with the
continuations on it; the pseudo-arclength tracer is `mechsyn.statics.branches.Tracer`. SI units.
Theory: [theory/branches.md](../../../docs/theory/branches.md#one-problem-two-drivers).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from mechsyn.model.geometry import frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics import symmetry
from mechsyn.statics.energy import derivatives, energy_gradient_hessian, equilibrium_near, leg_angle
from mechsyn.statics.energy import length_derivatives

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
            on_line = abs(float((np.asarray(self.point) - mirror.platform_point) @ mirror.platform_normal))
            along = abs(float(mirror.base_normal[self.index[0]])) <= symmetry.ROUNDOFF_ASYMMETRY
            return bool(
                along
                and on_line <= symmetry.ROUNDOFF_ASYMMETRY * max(1.0, float(np.max(np.abs(mirror.platform_point))))
            )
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
    the parameter value p (`model_at`), d(grad V)/dp at (p, q) (`slope`), and the length `ell` (m) that scales
    their tolerances and steps."""

    @property
    def ell(self) -> float: ...

    def model_at(self, p: float) -> SpringRPRModel: ...

    def slope(self, p: float, q: np.ndarray) -> np.ndarray: ...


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


@dataclass(frozen=True)
class Followed:
    """How a continuation ended: `status` "reached" (the end value, at `p`, pose `q`), "lost" (the equilibrium
    stops passing the test between `p`, where it still does at pose `q`, and `beyond`, bisected to adjacent
    doubles when bisecting), "start" (the start fails the test), "failed" (steps below the smallest without
    bisecting) or "budget" (the steps ran out)."""

    status: str
    p: float
    q: np.ndarray
    beyond: float | None = None


def natural(problem: Problem, keeps: Keeps, p0: float, end: float, q0: np.ndarray, steps: Steps) -> Followed:
    """Natural-parameter continuation of the equilibrium near q0 from p0 towards `end`, while it passes the test
    `keeps` (e.g. stable; a parameter that is a model field, not a torque): tangent dq/dp = -H^-1 d(grad V)/dp
    predicts, Newton corrects, a step is refused when Newton fails, the pose jumps more than 0.05 ell or the
    test fails (see `Steps` for the step control)."""
    ell = problem.ell
    model = problem.model_at(p0)  # the design at the current value p, built once a value
    q = _newton(model, np.asarray(q0, float), ell)
    if q is None or not keeps(model, q):
        return Followed("start", p0, np.asarray(q0, float))
    jump = 0.05 * ell

    def at(value: float, guess: np.ndarray) -> tuple[SpringRPRModel, np.ndarray] | None:
        m = problem.model_at(value)
        qq = _newton(m, guess, ell)
        if qq is None or np.hypot(*(qq[:2] - guess[:2])) > jump or not keeps(m, qq):
            return None
        return m, qq

    p, h = p0, steps.first
    for _ in range(steps.max_steps):
        if (end - p) * np.sign(h) <= 0:
            return Followed("reached", p, q)
        step = h if abs(h) < abs(end - p) else end - p
        H = energy_gradient_hessian(model, q)[2]
        try:
            guess = q - step * np.linalg.solve(H, problem.slope(p, q))
        except np.linalg.LinAlgError:  # a singular Hessian: no predictor, the corrector starts from q
            guess = q
        nxt = at(p + step, guess)
        if nxt is not None:
            p, (model, q), h = p + step, nxt, steps.grow * step
            continue
        if abs(step) > steps.min_step:
            h = step / 4
            continue
        if not steps.bisect:
            return Followed("failed", p, q)
        lo, hi, qlo = p, p + step, q  # passes at lo, not at hi: bisect to round-off
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            found = at(mid, qlo)  # no predictor: H is nearly singular here
            if found is None:
                hi = mid
            else:
                lo, qlo = mid, found[1]
        return Followed("lost", lo, qlo, hi)
    return Followed("budget", p, q)


# --- the three continuations --------------------------------------------------------------------------


def stability_limit(
    model: SpringRPRModel, q0: np.ndarray, par: Parameter, target: float, ell: float, max_steps: int = 2000
) -> float | None:
    """The value of the model field `par` nearest its nominal one, towards the value `target`, at which the
    stable equilibrium near q0 stops being stable; None when it stays stable up to `target`."""
    p0 = par.nominal
    scale = ell if par.kind in ("base", "platform") else abs(p0)  # the smallest step before bisection: 1e-6 of it
    problem = Varied(model, par, ell)
    stable = lambda m, q: _min_eig(m, q, ell) > 0
    out = natural(problem, stable, p0, target, q0, Steps((target - p0) / 50.0, 1.5, 1e-6 * scale, True, max_steps))
    if out.status == "start":
        return p0
    if out.status == "lost":
        assert out.beyond is not None
        return 0.5 * (out.p + out.beyond)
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
    return out.q if out.status == "reached" else None
