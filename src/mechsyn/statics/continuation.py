"""Natural-parameter continuation of one equilibrium, written once (`natural`), and the three continuations that
use it: `stability_limit`, `follow` and (in `mechsyn.statics.payload`) the payload capacity. Spec units.
Theory: [theory/branches.md](../../../docs/theory/branches.md#natural-continuation).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

from typing import Any

import numpy as np

from mechsyn.model.geometry import frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import energy_gradient_hessian, equilibrium_near, length_derivatives

PARAMETERS = ("stiffness", "free_length")
# an anchor coordinate: (model array, coordinate); the index i of a parameter is the anchor's (0-based)
ANCHOR_PARAMETERS = {
    "base_x": ("base", 0),
    "base_y": ("base", 1),
    "platform_x": ("platform", 0),
    "platform_y": ("platform", 1),
}


def parameter_value(model: SpringRPRModel, kind: str, i: int) -> float:
    """The value of parameter `kind` (PARAMETERS or ANCHOR_PARAMETERS) of spring or anchor i (SI)."""
    if kind in ANCHOR_PARAMETERS:
        part, c = ANCHOR_PARAMETERS[kind]
        return float(getattr(model, part)[i, c])
    return float(getattr(model, kind)[i])


def with_parameter(model: SpringRPRModel, kind: str, i: int, value: float) -> SpringRPRModel:
    if kind in ANCHOR_PARAMETERS:
        part, c = ANCHOR_PARAMETERS[kind]
        arr = np.array(getattr(model, part), float)
        arr[i, c] = value
        changed: dict[str, Any] = {part: frozen(arr)}
    else:
        arr = np.array(getattr(model, kind), float)
        arr[i] = value
        changed = {kind: frozen(arr)}
    return replace(model, **changed)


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


def _tangent(model: SpringRPRModel, q: np.ndarray, kind: str, i: int, ell: float) -> np.ndarray:
    """d(grad V)/dp of parameter (kind, i) at q."""
    if kind in ANCHOR_PARAMETERS:
        p, h = parameter_value(model, kind, i), 1e-6 * ell
        up = energy_gradient_hessian(with_parameter(model, kind, i, p + h), q)[1]
        down = energy_gradient_hessian(with_parameter(model, kind, i, p - h), q)[1]
        return (up - down) / (2 * h)
    t, g, _ = length_derivatives(model, q)
    return t.e[i] * g[i] if kind == "stiffness" else -model.stiffness[i] * g[i]


# --- the driver -----------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Problem:
    """What one natural continuation follows: the design at the parameter value p (`model_at`), d(grad V)/dp
    at (p, q) (`slope`), and the test an equilibrium must pass to stay on the followed branch (`keeps`, e.g.
    stable); `ell` (m) scales the Newton tolerances and the largest jump of one step (0.05 ell)."""

    model_at: Callable[[float], SpringRPRModel]
    slope: Callable[[float, np.ndarray], np.ndarray]
    keeps: Callable[[SpringRPRModel, np.ndarray], bool]
    ell: float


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


def natural(problem: Problem, p0: float, end: float, q0: np.ndarray, steps: Steps) -> Followed:
    """Natural-parameter continuation of the equilibrium near q0 from p0 towards `end`: tangent
    dq/dp = -H^-1 d(grad V)/dp predicts, Newton corrects, a step is refused when Newton fails, the pose jumps
    more than 0.05 ell or the test fails (see `Steps` for the step control)."""
    ell = problem.ell
    q = _newton(problem.model_at(p0), np.asarray(q0, float), ell)
    if q is None or not problem.keeps(problem.model_at(p0), q):
        return Followed("start", p0, np.asarray(q0, float))
    jump = 0.05 * ell

    def at(value: float, guess: np.ndarray) -> np.ndarray | None:
        m = problem.model_at(value)
        qq = _newton(m, guess, ell)
        if qq is None or np.hypot(*(qq[:2] - guess[:2])) > jump or not problem.keeps(m, qq):
            return None
        return qq

    p, h = p0, steps.first
    for _ in range(steps.max_steps):
        if (end - p) * np.sign(h) <= 0:
            return Followed("reached", p, q)
        step = h if abs(h) < abs(end - p) else end - p
        H = energy_gradient_hessian(problem.model_at(p), q)[2]
        try:
            guess = q - step * np.linalg.solve(H, problem.slope(p, q))
        except np.linalg.LinAlgError:  # a singular Hessian: no predictor, the corrector starts from q
            guess = q
        nxt = at(p + step, guess)
        if nxt is not None:
            p, q, h = p + step, nxt, steps.grow * step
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
            qm = at(mid, qlo)  # no predictor: H is nearly singular here
            if qm is None:
                hi = mid
            else:
                lo, qlo = mid, qm
        return Followed("lost", lo, qlo, hi)
    return Followed("budget", p, q)


# --- the three continuations --------------------------------------------------------------------------


def stability_limit(
    model: SpringRPRModel, q0: np.ndarray, kind: str, i: int, target: float, ell: float, max_steps: int = 2000
) -> float | None:
    """The value of parameter (kind, i) nearest its present one, towards the value `target`, at which the
    stable equilibrium near q0 stops being stable; None when it stays stable up to `target`."""
    p0 = parameter_value(model, kind, i)
    scale = ell if kind in ANCHOR_PARAMETERS else abs(p0)  # the smallest step before bisection: 1e-6 of it
    problem = Problem(
        lambda p: with_parameter(model, kind, i, p),
        lambda p, q: _tangent(with_parameter(model, kind, i, p), q, kind, i, ell),
        lambda m, q: _min_eig(m, q, ell) > 0,
        ell,
    )
    out = natural(problem, p0, target, q0, Steps((target - p0) / 50.0, 1.5, 1e-6 * scale, True, max_steps))
    if out.status == "start":
        return p0
    if out.status == "lost":
        assert out.beyond is not None
        return 0.5 * (out.p + out.beyond)
    return None


def _between(model: SpringRPRModel, other: SpringRPRModel, s: float) -> SpringRPRModel:
    """The design a fraction s of the way from `model` to `other` (every spring parameter and anchor
    coordinate linearly)."""
    mix: dict[str, Any] = {
        name: frozen((1 - s) * np.asarray(getattr(model, name), float) + s * np.asarray(getattr(other, name), float))
        for name in ("base", "platform", "stiffness", "free_length")
    }
    return replace(model, **mix)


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

    def design(s: float) -> SpringRPRModel:
        return other if s >= 1.0 else _between(model, other, s)

    def slope(s: float, q: np.ndarray) -> np.ndarray:
        d = 1e-6
        up = energy_gradient_hessian(_between(model, other, s + d), q)[1]
        down = energy_gradient_hessian(_between(model, other, s - d), q)[1]
        return (up - down) / (2 * d)

    problem = Problem(design, slope, lambda m, q: _index(m, q, ell) == index, ell)
    out = natural(problem, 0.0, 1.0, q0, Steps(1.0, 2.0, 4 * min_step, bisect=False, max_steps=100_000))
    return out.q if out.status == "reached" else None
