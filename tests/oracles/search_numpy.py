"""Test oracle: the numpy forms of the equilibrium search's loops (Newton multistart, polish, extended
polish, collapse-coordinate Newton) and of a leg angle's derivatives, as the product ran them before the
compiled core; the tests compare the core with them."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.equilibria import Progress
from mechsyn.statics.normalize import wrap
from mechsyn.statics.collapse import _pose, collapse_starts, converged_poses
from tests.oracles.energy_numpy import gradient_hessian_flat, solve_sym3, terms

SEARCH_NEWTON_ITERATIONS = 20


def force_scale(model: SpringRPRModel, R: float) -> float:
    return float(np.max(model.stiffness)) * R


def newton(
    model: SpringRPRModel,
    q0: np.ndarray,
    R: float,
    a0: np.ndarray,
    maxit: int = SEARCH_NEWTON_ITERATIONS,
    tol: float = 1e-13,
    progress: Progress | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised Newton on grad V = 0 from starts q0 (N, 3); returns (q, converged mask).

    Steps are capped (R/4 in t, 0.5 rad in phi); a pose whose Hessian is numerically singular
    takes a short scaled gradient step; a pose leaving |t - a0| <= 1.5 R or reaching l_i = 0 is
    dropped (no equilibrium lies there).  Convergence: every gradient component below `tol`
    relative to the force scale f0 = max k_i * R (and f0 R for the moment)."""
    q = np.array(q0, float)
    f0 = force_scale(model, R)
    sx_, sp_, det_scale = 1.0 / f0, 1.0 / (f0 * R), R / f0**3  # det relative to its scale (f0/R)^2 (f0 R)
    done = np.zeros(len(q), bool)
    # the poses still running, as rows x, y, phi of one (3, n) array compacted once per iteration: the loop
    # runs a fixed number of numpy calls per iteration, whatever the number of poses
    idx = np.arange(len(q))
    cur = q.T.copy()
    max_t, max_phi, far = 0.25 * R, 0.5, (1.5 * R) ** 2
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for it in range(maxit):
            if idx.size == 0:
                break
            K = gradient_hessian_flat(model, cur.T)
            gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp = K
            res = np.maximum(np.maximum(np.abs(gx), np.abs(gy)) * sx_, np.abs(gp) * sp_)
            finite = np.isfinite(res + hpp + hxx + hyy)
            conv = res < tol  # False where res is NaN
            if conv.any():
                done[idx[conv]] = True
                q[idx[conv]] = cur[:, conv].T
            step, det = solve_sym3(*K[3:], *K[:3])  # H step = grad V: the Newton step is -step
            bad = ~(np.abs(det) * det_scale >= 1e-14)  # (nearly) singular Hessian, or not finite
            if bad.any():  # a short gradient step instead
                step[:2, bad] = K[:2, bad] * (sx_ * 0.05 * R)
                step[2, bad] = gp[bad] * (sp_ * 0.05)
            sx, sy, sp = step
            f = np.minimum(1.0, np.minimum(max_t / np.sqrt(sx * sx + sy * sy), max_phi / np.abs(sp)))
            cur -= step * f
            dx, dy = cur[0] - a0[0], cur[1] - a0[1]
            keep = finite & ~conv & (dx * dx + dy * dy <= far)
            idx, cur = idx[keep], cur[:, keep]
            if progress is not None:
                progress((it + 1) / maxit)
    return q, done


def _flat(model: SpringRPRModel, q: np.ndarray):
    with np.errstate(all="ignore"):
        return gradient_hessian_flat(model, q)


def _residuals_of(K: np.ndarray) -> np.ndarray:
    """max |grad V^| per pose from the rows of `gradient_hessian_flat` (inf where undefined)."""
    r = np.maximum(np.maximum(np.abs(K[0]), np.abs(K[1])), np.abs(K[2]))
    return np.where(np.isfinite(r), r, np.inf)


def residuals(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """max |grad V^| per pose (inf where undefined)."""
    if len(q) == 0:
        return np.zeros(0)
    return _residuals_of(_flat(model, q))


def polish(model: SpringRPRModel, q: np.ndarray, steps: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """Guarded full Newton steps on poses (n, 3); returns (poses, residuals). One kernel evaluation per step:
    the trial poses' gradient decides the guard, and their Hessian gives the next step where they are kept."""
    q = np.array(q, float).reshape(-1, 3)
    if len(q) == 0:
        return q, np.zeros(0)
    K = _flat(model, q)
    res = _residuals_of(K)
    for _ in range(steps):
        gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp = K
        with np.errstate(all="ignore"):
            step, _ = solve_sym3(hxx, hxy, hxp, hyy, hyp, hpp, -gx, -gy, -gp)
        trial = q + step.T
        Kt = _flat(model, trial)
        r_new = _residuals_of(Kt)
        better = r_new < res
        if not np.any(better):
            break
        q[better], res[better], K[:, better] = trial[better], r_new[better], Kt[:, better]
    q[:, 2] = wrap(q[:, 2])
    return q, res


def _extended_polish(model: SpringRPRModel, q: np.ndarray, steps: int = 200) -> np.ndarray:
    """Newton in numpy longdouble on poses (n, 3) (the flat kernel and an adjugate 3x3 solve: numpy's
    LAPACK has no long double), until every step is below 1e-15 or `steps` are done."""
    ld = np.longdouble
    m = replace(
        model,
        base=model.base.astype(ld),
        platform=model.platform.astype(ld),
        stiffness=model.stiffness.astype(ld),
        free_length=model.free_length.astype(ld),
    )
    x = np.asarray(q, ld).copy()
    active = np.ones(len(x), bool)
    for _ in range(steps):
        if not active.any():
            break
        with np.errstate(all="ignore"):
            gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp = gradient_hessian_flat(m, x[active])
            step = solve_sym3(hxx, hxy, hxp, hyy, hyp, hpp, -gx, -gy, -gp)[0].T
        ok = np.all(np.isfinite(step), axis=1) & (np.max(np.abs(step), axis=1) < 1e-2)
        idx = np.flatnonzero(active)
        x[idx[ok]] += step[ok]
        small = ~ok | (np.max(np.abs(step), axis=1) < 1e-15)
        active[idx[small]] = False
    return x.astype(float)


def residual_jacobian(model: SpringRPRModel, leg: np.ndarray, v: np.ndarray):
    """(F, dF/dv) of the reduced system (module docstring) at v = (rho, psi, phi) (n, 3) about the springs
    `leg` (n,), entry by entry: F as three (n,) arrays, dF/dv as three rows of three (n,) arrays."""
    q = _pose(model, leg, v)
    with np.errstate(divide="ignore", invalid="ignore"):
        gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp = gradient_hessian_flat(model, q, exclude=leg)
    rho, psi, phi = v[:, 0], v[:, 1], v[:, 2]
    ce, se = np.cos(psi), np.sin(psi)
    c, s = np.cos(phi), np.sin(phi)
    px, py = model.platform[leg, 0], model.platform[leg, 1]
    rx, ry = c * px - s * py, s * px + c * py  # R(phi) P_i; n3 = (ry, -rx, 1)
    k, L = model.stiffness[leg], model.free_length[leg]

    def n1(v0, v1, v2):
        return ce * v0 + se * v1

    def n2(v0, v1, v2):
        return ce * v1 - se * v0

    def n3(v0, v1, v2):
        return ry * v0 - rx * v1 + v2

    # H m_b for m = (n1, rho n2, n3)
    h1 = (hxx * ce + hxy * se, hxy * ce + hyy * se, hxp * ce + hyp * se)
    h2 = (hxy * ce - hxx * se, hyy * ce - hxy * se, hyp * ce - hxp * se)
    h3 = (hxx * ry - hxy * rx + hxp, hxy * ry - hyy * rx + hyp, hxp * ry - hyp * rx + hpp)
    g1, g2 = n1(gx, gy, gp), n2(gx, gy, gp)
    F = (g1 + k * (rho - L), g2, n3(gx, gy, gp))
    J = [[n(*h1), rho * n(*h2), n(*h3)] for n in (n1, n2, n3)]
    J[0][0] = J[0][0] + k
    J[0][1] = J[0][1] + g2
    J[1][1] = J[1][1] - g1
    J[2][2] = J[2][2] + gx * rx + gy * ry
    return F, J


def _solve3(J, F):
    """(dv (3, n), det) of J dv = -F for many general 3x3 J (rows of (n,) arrays) by the adjugate."""
    (a, b, c), (d, e, f), (g, h, i) = J
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    r0, r1, r2 = -F[0], -F[1], -F[2]
    x = np.empty((3, len(det)))
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(A * r0 + (c * h - b * i) * r1 + (b * f - c * e) * r2, det, out=x[0])
        np.divide(B * r0 + (a * i - c * g) * r1 + (c * d - a * f) * r2, det, out=x[1])
        np.divide(C * r0 + (b * g - a * h) * r1 + (a * e - b * d) * r2, det, out=x[2])
    return x, det


def collapse_search(
    model: SpringRPRModel,
    singular: list[tuple[int, float]],
    grid_phi: int = 8,
    grid_psi: int = 2,
    maxit: int = 10,
    tol: float = 1e-13,
) -> np.ndarray:
    """`mechsyn.statics.collapse.collapse_search` with the Newton runs in numpy (the product's starts and poses)."""
    legs, v = collapse_starts(model, singular, grid_phi, grid_psi)
    L_max = float(np.max(model.free_length))
    done = np.zeros(len(v), bool)
    # the starts still running as one compacted (3, n) array (rho, psi, phi rows), as in the Cartesian Newton
    idx = np.arange(len(v))
    cur, leg = v.T.copy(), legs
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for _ in range(maxit):
            if idx.size == 0:
                break
            F, J = residual_jacobian(model, leg, cur.T)
            dv, det = _solve3(J, F)
            Fmax = np.maximum(np.maximum(np.abs(F[0]), np.abs(F[1])), np.abs(F[2]))
            ok = np.isfinite(Fmax + det) & (np.abs(det) > 1e-300)
            conv = ok & (Fmax < tol)
            if conv.any():
                done[idx[conv]] = True
                v[idx[conv]] = cur[:, conv].T
            # capped steps: rho by a quarter of the largest free length, angles by 0.3 rad
            f = np.minimum(
                1.0,
                np.minimum(
                    0.25 * L_max / np.maximum(np.abs(dv[0]), 1e-300),
                    0.3 / np.maximum(np.maximum(np.abs(dv[1]), np.abs(dv[2])), 1e-300),
                ),
            )
            cur += dv * f
            keep = ok & ~conv & (np.abs(cur[0]) < 4.0)  # dropped once it left the region (|d_i| > 4 region radii)
            idx, cur, leg = idx[keep], cur[:, keep], leg[keep]
    return converged_poses(model, legs, v, done)


def torque_terms_batch(model: SpringRPRModel, q: np.ndarray, i: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`torque_terms` over poses q (n, 3): theta_i (n,), grad (n, 3), hess (n, 3, 3) of leg i's angle."""
    t = terms(model, q)
    d, l, u, r = t.d[:, i], t.l[:, i], t.u[:, i], t.r[:, i]
    n = np.stack([-u[:, 1], u[:, 0]], -1)
    w = np.stack([n[:, 0], n[:, 1], -n[:, 0] * r[:, 1] + n[:, 1] * r[:, 0]], -1)
    b = np.stack([u[:, 0], u[:, 1], -u[:, 0] * r[:, 1] + u[:, 1] * r[:, 0]], -1)
    H = -(w[:, :, None] * b[:, None, :] + b[:, :, None] * w[:, None, :]) / (l**2)[:, None, None]
    H[:, 2, 2] -= np.einsum("nj,nj->n", n, r) / l
    return np.arctan2(d[:, 1], d[:, 0]), w / l[:, None], H
