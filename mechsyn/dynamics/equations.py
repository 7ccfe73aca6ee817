"""Equations of motion of the spring 3-RPR platform: M(q) q'' + C(q, q') = Q(q, q') + H(q) u.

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

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import energy, gradient, terms


def com_offset(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """s = R(phi) c, (..., 2)."""
    q = np.asarray(q, float)
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    return np.stack([c * model.com[0] - s * model.com[1], s * model.com[0] + c * model.com[1]], -1)


def mass_matrix(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    s = com_offset(model, q)
    m, I = model.mass, model.inertia
    M = np.zeros(np.shape(q)[:-1] + (3, 3))
    M[..., 0, 0] = M[..., 1, 1] = m
    M[..., 0, 2] = M[..., 2, 0] = -m * s[..., 1]
    M[..., 1, 2] = M[..., 2, 1] = m * s[..., 0]
    M[..., 2, 2] = I + m * float(model.com @ model.com)
    return M


def bias(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """C(q, q'): centripetal terms."""
    s = com_offset(model, q)
    w2 = np.asarray(qd)[..., 2] ** 2
    return np.stack([-model.mass * w2 * s[..., 0], -model.mass * w2 * s[..., 1], np.zeros_like(w2)], -1)


def input_matrix(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """H(q), (..., 3, 3): column i is the generalised force of a unit torque at A_i (1/m, 1/m, -)."""
    t = terms(model, q)
    n = np.stack([-t.u[..., 1], t.u[..., 0]], -1)
    ur = np.sum(t.u * t.r, -1)
    cols = np.concatenate([n, ur[..., None]], -1) / t.l[..., None]  # (..., 3 legs, 3 coords)
    return np.swapaxes(cols, -1, -2)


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


def kinetic_energy(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, mass_matrix(model, q), qd)


def total_energy(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    return kinetic_energy(model, q, qd) + energy(model, q)


def leg_angle(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """theta_i: angle of leg i (A_i -> B_i) from the x axis, (..., 3)."""
    t = terms(model, q)
    return np.arctan2(t.d[..., 1], t.d[..., 0])


def leg_params(model: SpringRPRModel) -> list[tuple[float, ...]]:
    """(px, py, ax, ay, k, L, c_d) of each spring as floats, for the float right-hand sides."""
    return [(float(model.platform[i, 0]), float(model.platform[i, 1]), float(model.base[i, 0]), float(model.base[i, 1]),
             float(model.stiffness[i]), float(model.free_length[i]), float(model.damping[i])) for i in range(3)]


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
