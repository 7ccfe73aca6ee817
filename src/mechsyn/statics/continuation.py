"""Following one equilibrium as one design parameter changes, to the point where it stops being stable.

A stable equilibrium q*(p) of V(q; p) moves smoothly with a spring's stiffness or free length, or an
anchor coordinate, p until
the smallest Hessian eigenvalue reaches zero: a fold (two equilibria meet and vanish; past it the
corrector finds no equilibrium nearby) or, in symmetric geometries, a branch point (it goes on as a
saddle). Natural-parameter continuation: the tangent dq/dp = -H^-1 d(grad V)/dp (exact for k_i and L_i,
where grad V is linear: d/dk_i = e_i g_i and d/dL_i = -k_i g_i; a central difference for an anchor
coordinate, a predictor only) predicts, Newton on grad V = 0 corrects,
the step halves when Newton fails or the equilibrium jumps, and the first loss of stability is then
bracketed and bisected to round-off in p. Every equilibrium here is in the spec's units.
"""

from __future__ import annotations

from dataclasses import replace

from typing import Any

import numpy as np

from mechsyn.model.geometry import frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import energy_gradient_hessian, equilibrium_near, length_derivatives

PARAMETERS = ("stiffness", "free_length")
# an anchor coordinate: (model array, coordinate); the index i of a parameter is the anchor's (0-based)
ANCHOR_PARAMETERS = {"base_x": ("base", 0), "base_y": ("base", 1), "platform_x": ("platform", 0),
                     "platform_y": ("platform", 1)}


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
    return equilibrium_near(model, q, maxit=iters, step_abs=(1e-15 * scale, 1e-15 * scale, 1e-15),
                            g_tol=1e-10 * float(np.max(model.stiffness)) * scale)


def _min_eig(model: SpringRPRModel, q: np.ndarray, ell: float) -> float:
    H = energy_gradient_hessian(model, q)[2]
    S = np.diag([1.0, 1.0, 1.0 / ell])
    return float(np.linalg.eigvalsh(S @ H @ S)[0])


def _tangent(model: SpringRPRModel, q: np.ndarray, kind: str, i: int, ell: float) -> np.ndarray:
    if kind in ANCHOR_PARAMETERS:
        p, h = parameter_value(model, kind, i), 1e-6 * ell
        up = energy_gradient_hessian(with_parameter(model, kind, i, p + h), q)[1]
        down = energy_gradient_hessian(with_parameter(model, kind, i, p - h), q)[1]
        dgrad = (up - down) / (2 * h)
    else:
        t, g, _ = length_derivatives(model, q)
        dgrad = t.e[i] * g[i] if kind == "stiffness" else -model.stiffness[i] * g[i]
    H = energy_gradient_hessian(model, q)[2]
    return -np.linalg.solve(H, dgrad)


def stability_limit(model: SpringRPRModel, q0: np.ndarray, kind: str, i: int, target: float, ell: float,
                    max_steps: int = 2000) -> float | None:
    """The value of parameter (kind, i) nearest its present one, towards the value `target`, at which the
    stable equilibrium near q0 stops being stable; None when it stays stable up to `target`."""
    p0 = parameter_value(model, kind, i)
    scale = ell if kind in ANCHOR_PARAMETERS else abs(p0)  # the smallest step before bisection: 1e-6 of it
    q = _newton(model, q0, ell)
    if q is None or _min_eig(model, q, ell) <= 0:
        return p0
    p, h = p0, (target - p0) / 50.0
    jump = 0.05 * ell

    def stable_at(value: float, guess: np.ndarray) -> np.ndarray | None:
        m = with_parameter(model, kind, i, value)
        qq = _newton(m, guess, ell)
        if qq is None or np.hypot(*(qq[:2] - guess[:2])) > jump or _min_eig(m, qq, ell) <= 0:
            return None
        return qq

    for _ in range(max_steps):
        if (target - p) * np.sign(h) <= 0:
            return None
        step = h if abs(h) < abs(target - p) else target - p
        guess = q + step * _tangent(with_parameter(model, kind, i, p), q, kind, i, ell)
        nxt = stable_at(p + step, guess)
        if nxt is not None:
            p, q = p + step, nxt
            h *= 1.5
            continue
        if abs(step) > 1e-6 * scale:
            h = step / 4
            continue
        # bracketed: stable at p, not at p + step; bisect to round-off
        lo, hi, qlo = p, p + step, q
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            if mid in (lo, hi):
                break
            qm = stable_at(mid, qlo)  # no tangent: H is nearly singular here
            if qm is None:
                hi = mid
            else:
                lo, qlo = mid, qm
        return 0.5 * (lo + hi)
    return None


def _between(model: SpringRPRModel, other: SpringRPRModel, s: float) -> SpringRPRModel:
    """The design a fraction s of the way from `model` to `other` (every spring parameter and anchor
    coordinate linearly)."""
    mix: dict[str, Any] = {name: frozen((1 - s) * np.asarray(getattr(model, name), float) + s * np.asarray(getattr(other, name), float))
           for name in ("base", "platform", "stiffness", "free_length")}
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


def follow(model: SpringRPRModel, other: SpringRPRModel, q0: np.ndarray, ell: float, index: int = 0,
           min_step: float = 1e-4) -> np.ndarray | None:
    """The equilibrium of Morse index `index` (0: a stable state, 1: a saddle) near q0 of `model`, followed
    while the design moves linearly to `other`: its pose in `other` (m, m, rad), or None when on the way it
    changes index (a fold or branch point) or jumps (more than 0.05 ell in one step down to `min_step`).

    Natural continuation in the fraction s: the tangent dq/ds = -H^-1 d(grad V)/ds (central difference in
    s) predicts, Newton corrects, the step doubles on success and quarters on failure."""
    q = _newton(model, q0, ell)
    if q is None or _index(model, q, ell) != index:
        return None
    s, h, jump = 0.0, 1.0, 0.05 * ell
    while s < 1.0:
        step = min(h, 1.0 - s)
        here = _between(model, other, s)
        d = 1e-6
        up = energy_gradient_hessian(_between(model, other, s + d), q)[1]
        down = energy_gradient_hessian(_between(model, other, s - d), q)[1]
        H = energy_gradient_hessian(here, q)[2]
        try:
            guess = q - step * np.linalg.solve(H, (up - down) / (2 * d))
        except np.linalg.LinAlgError:
            return None
        there = _between(model, other, s + step) if s + step < 1.0 else other
        qq = _newton(there, guess, ell)
        if qq is not None and np.hypot(*(qq[:2] - guess[:2])) <= jump and _index(there, qq, ell) == index:
            s, q, h = s + step, qq, min(2 * step, 1.0)
            continue
        h = step / 4
        if h < min_step:
            return None
    return q
