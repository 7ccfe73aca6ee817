"""Equations of motion of the spring 3-RPR platform, M(q) q'' + C(q, q') = Q(q, q') + H(q) u, evaluated by the
compiled core (`mechsyn._core`, `src/core/dynamics.hpp`).
Theory: [theory/dynamics.md](../../../docs/theory/dynamics.md#where-the-equations-are-written).
"""

from __future__ import annotations

import numpy as np

from mechsyn import _core
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import energy, leg_angle, packed


def com_offset(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """s = R(phi) c (m), (..., 2): the COM from the platform origin, in the world frame."""
    q = np.asarray(q, float)
    c, s = np.cos(q[..., 2]), np.sin(q[..., 2])
    return np.stack([c * model.com[0] - s * model.com[1], s * model.com[0] + c * model.com[1]], -1)


def mass_matrix(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """M(q) (..., 3, 3) = [[m, 0, -m s_y], [0, m, m s_x], [-m s_y, m s_x, I + m |c|^2]] (kg, kg m, kg m^2)."""
    s = com_offset(model, q)
    m, I = model.mass, model.inertia
    M = np.zeros(np.shape(q)[:-1] + (3, 3))
    M[..., 0, 0] = M[..., 1, 1] = m
    M[..., 0, 2] = M[..., 2, 0] = -m * s[..., 1]
    M[..., 1, 2] = M[..., 2, 1] = m * s[..., 0]
    M[..., 2, 2] = I + m * float(model.com @ model.com)
    return M


def input_matrix(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """H(q), (..., 3, 3): column i is the generalised force of a unit torque at A_i, dtheta_i/dq (1/m, 1/m, -)."""
    q = np.asarray(q, float)
    flat = q.reshape(-1, 3)
    cols = np.stack([leg_angle(model, flat, i)[1] for i in range(3)], -1)  # (n, 3 coords, 3 legs)
    return cols.reshape(q.shape[:-1] + (3, 3))


def body(model: SpringRPRModel) -> np.ndarray:
    """The platform's inertia and the springs' damping as the core takes them: (m, I, c_x, c_y, c_1, c_2, c_3)."""
    return np.array([model.mass, model.inertia, model.com[0], model.com[1], *model.damping], float)


def motion(
    model: SpringRPRModel, q: np.ndarray, qd: np.ndarray, u: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(q'' (..., 3), power of damping and actuators (...) in W) at states (q, q') (..., 3) under torques u."""
    q, qd = np.broadcast_arrays(np.asarray(q, float), np.asarray(qd, float))
    u = np.zeros(q.shape) if u is None else np.broadcast_to(np.asarray(u, float), q.shape)
    lead = q.shape[:-1]
    c = lambda a: np.ascontiguousarray(a.reshape(-1, 3))  # noqa: E731
    qdd, power = _core.motion(packed(model), body(model), c(q), c(qd), c(u))
    return qdd.reshape(lead + (3,)), power.reshape(lead)


def accelerations(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray, u: np.ndarray | None = None) -> np.ndarray:
    """q'' = M^-1 (Q + H u - C) (m/s^2, m/s^2, rad/s^2), (..., 3)."""
    return motion(model, q, qd, u)[0]


def kinetic_energy(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """T = 1/2 q'^T M q' (J)."""
    return 0.5 * np.einsum("...i,...ij,...j->...", qd, mass_matrix(model, q), qd)


def total_energy(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray) -> np.ndarray:
    """T + V (J)."""
    return kinetic_energy(model, q, qd) + energy(model, q)
