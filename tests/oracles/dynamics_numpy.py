"""Test oracle: the equations of motion in numpy (matrix form, closed-form batch, float right-hand side), as the
product ran them before the compiled core.

Equations of motion of the spring 3-RPR platform: M(q) q'' + C(q, q') = Q(q, q') + H(q) u.

Coordinates q = (x, y, phi) of the platform frame (origin t, rotation phi).  The COM is
r_c = t + R(phi) c, with J_c = dr_c/dq = [I_2 | perp(R c)], so the kinetic energy is
T = 1/2 m |J_c q'|^2 + 1/2 I phi'^2 and
  M = m J_c^T J_c + I e_phi e_phi^T
    = [[m, 0, -m s_y], [0, m, m s_x], [-m s_y, m s_x, I + m |c|^2]],  s = R(phi) c,
  C = m J_c^T (-phi'^2 s) = (-m phi'^2 s_x, -m phi'^2 s_y, 0)       (from r_c'' = J_c q'' - phi'^2 s).
Forces: springs -grad V (mechsyn.statics.energy); viscous damping along each spring,
-c_i l_i' dl_i/dq with l_i' = dl_i/dq . q'; an actuator at base joint A_i applies a torque tau_i to
its massless leg, which pushes the platform at B_i with tau_i / l_i along perp(u_i): by virtual
work its column of H is dtheta_i/dq = [perp(u_i); r_i . u_i] / l_i (theta_i = angle of leg i).
Power balance: dE/dt = q'^T (Q_damping + H u), E = T + V.
"""

from __future__ import annotations

import math

import numpy as np

from mechsyn.dynamics.control import _Singular, _wrap, output
from mechsyn.kinematics import quintic
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.dynamics.equations import com_offset, input_matrix, mass_matrix
from mechsyn.statics.energy import terms
from tests.oracles.energy_numpy import gradient


def bias(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """C(q, q'): centripetal terms."""
    s = com_offset(model, q)
    w2 = np.asarray(qd)[..., 2] ** 2
    return np.stack([-model.mass * w2 * s[..., 0], -model.mass * w2 * s[..., 1], np.zeros_like(w2)], -1)


def passive_forces(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """-grad V plus spring damping, (..., 3)."""
    Q = -gradient(model, q)
    if np.any(model.damping > 0):
        t = terms(model, q)
        cr = t.r[..., 0] * t.u[..., 1] - t.r[..., 1] * t.u[..., 0]
        g = np.concatenate([t.u, cr[..., None]], -1)  # dl_i/dq
        ldot = np.einsum("...ij,...j->...i", g, qd)
        Q = Q - np.einsum("...i,...ij->...j", model.damping * ldot, g)
    return Q


def damping_power(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """Power of the damping forces (W, <= 0)."""
    return np.einsum("...j,...j->...", passive_forces(model, q, qd) + gradient(model, q), qd)


def accelerations(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
    """q'' = M^-1 (Q + H u - C)."""
    rhs = passive_forces(model, q, qd) - bias(model, q, qd)
    if u is not None:
        rhs = rhs + np.einsum("...ij,...j->...i", input_matrix(model, q), u)
    return np.linalg.solve(mass_matrix(model, q), rhs[..., None])[..., 0]


def batch_accelerations(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray, u: np.ndarray) -> np.ndarray:
    """`accelerations` for a batch of states (B, 3) and torques (B, 3), in closed form (`scalar_rhs`'s
    formulas on arrays: one pass over the springs, the mass matrix inverted by hand). Many short batched
    integrations (multiple shooting) call it; the general function pays numpy's overhead several times over."""
    m, I = model.mass, model.inertia
    c, s = np.cos(q[:, 2]), np.sin(q[:, 2])
    x, y, vx, vy, w = q[:, 0], q[:, 1], qd[:, 0], qd[:, 1], qd[:, 2]
    Fx = np.zeros_like(x)
    Fy = np.zeros_like(x)
    Fp = np.zeros_like(x)
    for i in range(3):
        px, py = model.platform[i]
        rx, ry = c * px - s * py, s * px + c * py
        dx, dy = x + rx - model.base[i, 0], y + ry - model.base[i, 1]
        l = np.sqrt(dx * dx + dy * dy)
        ux, uy = dx / l, dy / l
        gp = rx * uy - ry * ux
        f = -model.stiffness[i] * (l - model.free_length[i])
        if model.damping[i]:
            f = f - model.damping[i] * (ux * vx + uy * vy + gp * w)
        ti = u[:, i]
        Fx += f * ux - ti * uy / l
        Fy += f * uy + ti * ux / l
        Fp += f * gp + ti * (ux * rx + uy * ry) / l
    sx, sy = c * model.com[0] - s * model.com[1], s * model.com[0] + c * model.com[1]
    Fx += m * w * w * sx
    Fy += m * w * w * sy
    alpha = (Fp + sy * Fx - sx * Fy) / I
    return np.stack([Fx / m + sy * alpha, Fy / m - sx * alpha, alpha], -1)


def leg_angle(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """theta_i: angle of leg i (A_i -> B_i) from the x axis, (..., 3)."""
    t = terms(model, q)
    return np.arctan2(t.d[..., 1], t.d[..., 0])


def leg_params(model: SpringRPRModel) -> list[tuple[float, ...]]:
    """(px, py, ax, ay, k, L, c_d) of each spring as floats, for the float right-hand sides."""
    return [
        (
            float(model.platform[i, 0]),
            float(model.platform[i, 1]),
            float(model.base[i, 0]),
            float(model.base[i, 1]),
            float(model.stiffness[i]),
            float(model.free_length[i]),
            float(model.damping[i]),
        )
        for i in range(3)
    ]


def leg_state(leg: tuple, x: float, y: float, c: float, s: float, vx: float, vy: float, w: float) -> tuple:
    """One spring of the float right-hand sides: leg = (px, py, ax, ay, k, L, c_d) at pose (x, y) with
    cos/sin phi = c, s and velocity (vx, vy, w). Returns (rx, ry, l, ux, uy, r x u, the force along u of
    spring and damper (N, + pushing B away from A), the damper's share, dl/dt)."""
    px, py, ax, ay, k, L, cd = leg
    rx, ry = c * px - s * py, s * px + c * py
    dx, dy = x + rx - ax, y + ry - ay
    l = math.hypot(dx, dy)
    ux, uy = dx / l, dy / l
    gp = rx * uy - ry * ux
    ldot = ux * vx + uy * vy + gp * w if cd else 0.0
    f_d = -cd * ldot
    return rx, ry, l, ux, uy, gp, -k * (l - L) + f_d, f_d, ldot


def scalar_rhs(model: SpringRPRModel, torque_of):
    """Right-hand side f(t, y) for solve_ivp with y = (q, q', W), W the work of damping and actuators.

    The same equations as `accelerations`, written out with floats for one state: solve_ivp calls it
    thousands of times on a single state, where numpy's per-call overhead would dominate.  The mass
    matrix is inverted in closed form: with F = Q + H u - C,
    phi'' = (F_phi + s_y F_x - s_x F_y) / I, x'' = F_x / m + s_y phi'', y'' = F_y / m - s_x phi''."""
    m, I = model.mass, model.inertia
    cx, cy = float(model.com[0]), float(model.com[1])
    legs = leg_params(model)

    def f(t, y):
        x, yy, phi, vx, vy, w = y[0], y[1], y[2], y[3], y[4], y[5]
        tau = torque_of(t)
        c, s = math.cos(phi), math.sin(phi)
        Fx = Fy = Fp = 0.0
        power = 0.0
        for i, leg in enumerate(legs):
            rx, ry, l, ux, uy, gp, f_spring, f_d, ldot = leg_state(leg, x, yy, c, s, vx, vy, w)
            power += f_d * ldot
            Fx += f_spring * ux
            Fy += f_spring * uy
            Fp += f_spring * gp
            ti = float(tau[i])
            if ti:
                hx, hy, hp = -uy / l, ux / l, (ux * rx + uy * ry) / l
                Fx += ti * hx
                Fy += ti * hy
                Fp += ti * hp
                power += ti * (hx * vx + hy * vy + hp * w)
        sx, sy = c * cx - s * cy, s * cx + c * cy
        Fx += m * w * w * sx  # - C
        Fy += m * w * w * sy
        alpha = (Fp + sy * Fx - sx * Fy) / I
        return [vx, vy, w, Fx / m + sy * alpha, Fy / m - sx * alpha, alpha, power]

    return f


def control_law(
    model: SpringRPRModel,
    kind: str,
    legs: list[int],
    y0: np.ndarray,
    y1: np.ndarray,
    angular: np.ndarray,
    duration: float,
    kp: float,
    kd: float,
):
    """u(t, q, q') (torques of the actuators `legs`) of the computed-torque law (module docstring)."""

    def law(t, q, qd):
        M = mass_matrix(model, q)
        Q = passive_forces(model, q, qd) - bias(model, q, qd)
        y, Dh, kappa, _ = output(model, kind, legs, q, qd)
        Minv_H = np.linalg.solve(M, input_matrix(model, q)[:, legs])
        L = Dh @ Minv_H
        if np.linalg.cond(L) > 1e12:
            raise _Singular(t)
        s, ds, dds = quintic(np.array([t]), duration)
        dy = _wrap(y1 - y0, angular)
        yd, ydd, yddd = y0 + s[0] * dy, ds[0] * dy, dds[0] * dy
        v = yddd + kd * (ydd - Dh @ qd) + kp * _wrap(yd - y, angular)
        return np.linalg.solve(L, v - Dh @ np.linalg.solve(M, Q) - kappa)

    return law


def fast_law(
    model: SpringRPRModel,
    kind: str,
    legs: list[int],
    y0: np.ndarray,
    y1: np.ndarray,
    angular: np.ndarray,
    duration: float,
    kp: float,
    kd: float,
):
    """The law of `control_law` with the closed-loop accelerations, written out with floats for one state:
    f(t, q, q') -> (u, q''), u the torques of `legs` (N m), q'' = M^-1 (Q - C + H u).

    solve_ivp calls it thousands of times on a single state, where numpy's per-call overhead dominated
    (0.4-2.7 s a run). Same equations: M^-1 in closed form (see `mechsyn.dynamics.equations.scalar_rhs`),
    the p x p decoupling matrix solved by Cramer's rule; its conditioning is checked as in `control_law`
    (for p = 3 by the Frobenius condition number, which bounds the 2-norm one from above).
    `tests/test_dynamics.py` checks it against `control_law` and `accelerations` at random states."""
    m, I = model.mass, model.inertia
    cx, cy = float(model.com[0]), float(model.com[1])
    springs = leg_params(model)
    p = len(legs)
    dy_goal = [float(v) for v in _wrap(np.asarray(y1, float) - y0, angular)]
    y0f, ang = [float(v) for v in y0], [bool(a) for a in angular]
    two_pi = 2 * math.pi

    def minv(fx, fy, fp, sx, sy):  # M^-1 (fx, fy, fp)
        alpha = (fp + sy * fx - sx * fy) / I
        return fx / m + sy * alpha, fy / m - sx * alpha, alpha

    def f(t, q, qd):
        x, y, phi = float(q[0]), float(q[1]), float(q[2])
        vx, vy, w = float(qd[0]), float(qd[1]), float(qd[2])
        c, s = math.cos(phi), math.sin(phi)
        sx, sy = c * cx - s * cy, s * cx + c * cy
        Fx, Fy, Fp = m * w * w * sx, m * w * w * sy, 0.0  # -C
        H, geo = [], []
        for leg in springs:
            rx, ry, l, ux, uy, gp, fs, _, _ = leg_state(leg, x, y, c, s, vx, vy, w)
            Fx += fs * ux
            Fy += fs * uy
            Fp += fs * gp
            H.append((-uy / l, ux / l, (ux * rx + uy * ry) / l))
            geo.append((ux * l, uy * l, rx, ry, l))
        a = minv(Fx, Fy, Fp, sx, sy)
        B = [minv(*H[i], sx, sy) for i in legs]  # M^-1 H columns of the actuated legs
        if kind == "pose":
            yv, Dh, kap = [x, y, phi], [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)], [0.0, 0.0, 0.0]
        elif kind == "origin":
            yv, Dh, kap = [x, y], [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [0.0, 0.0]
        elif kind == "com":
            yv, Dh, kap = [x + sx, y + sy], [(1.0, 0.0, -sy), (0.0, 1.0, sx)], [-w * w * sx, -w * w * sy]
        else:  # theta
            yv, Dh, kap = [], [], []
            for i in legs:
                dx, dy, rx, ry, l = geo[i]
                l2 = l * l
                ddx, ddy = vx - w * ry, vy + w * rx
                a0x, a0y = -w * w * rx, -w * w * ry
                yv.append(math.atan2(dy, dx))
                Dh.append(H[i])
                kap.append((dx * a0y - dy * a0x) / l2 - 2 * (dx * ddy - dy * ddx) * (dx * ddx + dy * ddy) / (l2 * l2))
        u_ = min(max(t / duration, 0.0), 1.0)
        sv = u_**3 * (10 - 15 * u_ + 6 * u_ * u_)
        ds = 30 * u_**2 * (1 - u_) ** 2 / duration
        dds = 60 * u_ * (1 - u_) * (1 - 2 * u_) / duration**2
        rhs, Lm = [], []
        for r in range(p):
            dh = Dh[r]
            e = y0f[r] + sv * dy_goal[r] - yv[r]
            if ang[r]:
                e = (e + math.pi) % two_pi - math.pi
            vel = dh[0] * vx + dh[1] * vy + dh[2] * w
            v = dds * dy_goal[r] + kd * (ds * dy_goal[r] - vel) + kp * e
            rhs.append(v - (dh[0] * a[0] + dh[1] * a[1] + dh[2] * a[2]) - kap[r])
            Lm.append([dh[0] * b[0] + dh[1] * b[1] + dh[2] * b[2] for b in B])
        u = _solve_small(Lm, rhs, t)
        qdd = [a[j] + sum(B[k][j] * u[k] for k in range(p)) for j in range(3)]
        return u, qdd

    return f


def _solve_small(A: list[list[float]], b: list[float], t: float) -> list[float]:
    """Solve the p x p system (p <= 3) by Cramer's rule; _Singular(t) when cond(A) > 1e12 (2-norm)."""
    p = len(b)
    if p == 1:
        if A[0][0] == 0.0 or not math.isfinite(A[0][0]):
            raise _Singular(t)
        return [b[0] / A[0][0]]
    if p == 2:
        (a, bb), (c, d) = A
        det = a * d - bb * c
        fro2 = a * a + bb * bb + c * c + d * d  # sigma1^2 + sigma2^2; det = sigma1 sigma2
        disc = math.sqrt(max(fro2 * fro2 - 4 * det * det, 0.0))
        s2min = 0.5 * (fro2 - disc)
        if det == 0.0 or s2min <= 0.0 or math.sqrt(max(0.5 * (fro2 + disc), 0.0) / s2min) > 1e12:
            raise _Singular(t)
        return [(b[0] * d - bb * b[1]) / det, (a * b[1] - c * b[0]) / det]
    (a, bb, c), (d, e, f), (g, h, i) = A
    co = [
        [e * i - f * h, c * h - bb * i, bb * f - c * e],
        [f * g - d * i, a * i - c * g, c * d - a * f],
        [d * h - e * g, bb * g - a * h, a * e - bb * d],
    ]  # adjugate
    det = a * co[0][0] + bb * co[1][0] + c * co[2][0]
    if det == 0.0 or not math.isfinite(det):
        raise _Singular(t)
    # Frobenius condition number: >= the 2-norm one and at most 3 times it (a conservative test)
    fro = math.sqrt(sum(v * v for row in A for v in row))
    fro_inv = math.sqrt(sum(v * v for row in co for v in row)) / abs(det)
    if fro * fro_inv > 1e12:
        raise _Singular(t)
    return [(co[r][0] * b[0] + co[r][1] * b[1] + co[r][2] * b[2]) / det for r in range(3)]
