"""Following one equilibrium as one spring parameter changes, to the point where it stops being stable.

A stable equilibrium q*(p) of V(q; p) moves smoothly with a spring's stiffness or free length p until
the smallest Hessian eigenvalue reaches zero: a fold (two equilibria meet and vanish; past it the
corrector finds no equilibrium nearby) or, in symmetric geometries, a branch point (it goes on as a
saddle). Natural-parameter continuation: the tangent dq/dp = -H^-1 d(grad V)/dp (exact: grad V is
linear in k_i and L_i, d/dk_i = e_i g_i and d/dL_i = -k_i g_i) predicts, Newton on grad V = 0 corrects,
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


def with_parameter(model: SpringRPRModel, kind: str, i: int, value: float) -> SpringRPRModel:
    arr = np.array(getattr(model, kind), float)
    arr[i] = value
    changed: dict[str, Any] = {kind: frozen(arr)}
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


def _tangent(model: SpringRPRModel, q: np.ndarray, kind: str, i: int) -> np.ndarray:
    t, g, _ = length_derivatives(model, q)
    dgrad = t.e[i] * g[i] if kind == "stiffness" else -model.stiffness[i] * g[i]
    H = energy_gradient_hessian(model, q)[2]
    return -np.linalg.solve(H, dgrad)


def stability_limit(model: SpringRPRModel, q0: np.ndarray, kind: str, i: int, factor_limit: float, ell: float,
                    max_steps: int = 2000) -> float | None:
    """The value of parameter (kind, i) nearest its present one, towards `factor_limit` times it, at which
    the stable equilibrium near q0 stops being stable; None when it stays stable up to the limit."""
    p0 = float(getattr(model, kind)[i])
    target = p0 * factor_limit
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
        guess = q + step * _tangent(with_parameter(model, kind, i, p), q, kind, i)
        nxt = stable_at(p + step, guess)
        if nxt is not None:
            p, q = p + step, nxt
            h *= 1.5
            continue
        if abs(step) > 1e-6 * abs(p0):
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
