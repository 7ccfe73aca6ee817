"""Actuator torques of a 3-RRR whose three base joints are actuated (inverse dynamics, no gravity).
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#actuator-torques).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mechsyn.balance.bodies import Body, Rotor
from mechsyn.errors import AnalysisError
from mechsyn.kinematics import LegMotion, PoseTrajectory, joint_pose_jacobian, pose_text
from mechsyn.model.geometry import perp, rot
from mechsyn.model.three_rrr import ThreeRRRModel

SINGULAR_COND = 1e-9  # |det J_a| relative to its scale below which the actuators lose control of the platform


def leg_parameters(bodies: list[Body], rotors: list[Rotor]) -> np.ndarray:
    """(P11, P22, P12) of one leg (kg m^2): the bodies' inertia about O_i plus the geared rotors'."""
    p = np.zeros(3)
    for b in bodies:
        al, be = b.com
        p += b.mass * np.array([al * al, be * be, al * be])
        p[0 if b.frame == "proximal" else 1] += b.inertia
    for r in rotors:
        p[0 if r.geared_to == "proximal" else 1] += r.gear_ratio**2 * r.inertia
    return p


def leg_forces(params: np.ndarray, motion: LegMotion) -> tuple[np.ndarray, np.ndarray]:
    """(Q_th1, Q_th2), each (N, 3) in N m, of the three legs with parameters `params` (3, 3)."""
    P11, P22, P12 = (params[:, k] for k in range(3))
    w1, w2 = motion.dth1, motion.dth1 + motion.dth2
    dw1, dw2 = motion.ddth1, motion.ddth1 + motion.ddth2
    c, s = np.cos(motion.th2), np.sin(motion.th2)
    q1 = P11 * dw1 + P12 * (c * dw2 - s * w2**2)
    q2 = P22 * dw2 + P12 * (c * dw1 + s * w1**2)
    return q1 + q2, q2


def platform_force(model: ThreeRRRModel, traj: PoseTrajectory) -> np.ndarray:
    """f_P (N, 3): the platform's generalised inertia force conjugate to (x, y, phi) (N, N, N m)."""
    c = np.einsum("nij,j->ni", rot(traj.q[:, 2]), model.platform_com)
    ac = traj.qdd[:, :2] + traj.qdd[:, 2:3] * perp(c) - traj.qd[:, 2:3] ** 2 * c
    m = model.platform_mass
    return np.column_stack([m * ac, m * np.einsum("ni,ni->n", perp(c), ac) + model.platform_inertia * traj.qdd[:, 2]])


@dataclass(frozen=True)
class TorqueBasis:
    """tau(t) = platform + sum_(leg i, parameter k) params[i, k] * legs[:, :, i, k], along one trajectory."""

    t: np.ndarray  # (N,) s
    platform: np.ndarray  # (N, 3) torques that drive the platform alone (N m)
    legs: np.ndarray  # (N, 3 actuators, 3 legs, 3 parameters) torque per unit P (N m per kg m^2)
    energy_platform: np.ndarray  # (N,) platform kinetic energy (J)
    energy_legs: np.ndarray  # (N, 3 legs, 3 parameters) leg kinetic energy per unit P (J per kg m^2)

    def torques(self, params: np.ndarray) -> np.ndarray:
        """(N, 3) actuator torques for leg parameters `params` (3 legs, 3)."""
        return self.platform + np.einsum("naik,ik->na", self.legs, params)

    def kinetic_energy(self, params: np.ndarray) -> np.ndarray:
        """(N,) total kinetic energy (J)."""
        return self.energy_platform + np.einsum("nik,ik->n", self.energy_legs, params)


def torque_basis(model: ThreeRRRModel, traj: PoseTrajectory, motion: LegMotion) -> TorqueBasis:
    """The linear map from leg parameters to actuator torques along `traj` (the module's theory page).

    AnalysisError where J_a is singular (the platform could move with the actuators locked)."""
    theta = np.column_stack([motion.th1, motion.th2])
    J = joint_pose_jacobian(model, traj.q, theta)  # (N, 6, 3)
    Ja = J[:, :3, :]
    det = np.linalg.det(Ja)
    scale = np.prod(np.linalg.norm(Ja, axis=2), axis=1)
    bad = np.flatnonzero(np.abs(det) <= SINGULAR_COND * scale)
    if bad.size:
        n = int(bad[0])
        raise AnalysisError(
            f"the base actuators lose control of the platform (d theta_1..3 / d pose is singular) "
            f"at t = {traj.t[n]:.6g} s, pose {pose_text(traj.q[n])}"
        )
    JaT = np.transpose(Ja, (0, 2, 1))
    N = len(traj.t)
    f = np.zeros((N, 3, 3, 3))  # generalised force per unit parameter: (N, q, leg, parameter)
    T = np.zeros((N, 3, 3))
    w1, w2 = motion.dth1, motion.dth1 + motion.dth2
    for k in range(3):
        unit = np.zeros((3, 3))
        unit[:, k] = 1.0
        q1, q2 = leg_forces(unit, motion)
        f[:, :, :, k] = q1[:, None, :] * np.transpose(J[:, :3, :], (0, 2, 1)) + q2[:, None, :] * np.transpose(
            J[:, 3:, :], (0, 2, 1)
        )
    T[:, :, 0] = 0.5 * w1**2
    T[:, :, 1] = 0.5 * w2**2
    T[:, :, 2] = w1 * w2 * np.cos(motion.th2)
    legs = np.linalg.solve(JaT[:, None], f.reshape(N, 3, 9).transpose(0, 2, 1)[..., None])[..., 0]  # (N, 9, 3)
    legs = legs.reshape(N, 3, 3, 3).transpose(0, 3, 1, 2)
    plat = np.linalg.solve(JaT, platform_force(model, traj)[..., None])[..., 0]
    c = np.einsum("nij,j->ni", rot(traj.q[:, 2]), model.platform_com)
    vc = traj.qd[:, :2] + traj.qd[:, 2:3] * perp(c)
    e_plat = 0.5 * model.platform_mass * np.sum(vc**2, axis=1) + 0.5 * model.platform_inertia * traj.qd[:, 2] ** 2
    return TorqueBasis(traj.t, plat, legs, e_plat, T)


def summary(tau: np.ndarray) -> dict[str, list[float]]:
    """Peak |tau| and RMS tau per actuator (N m)."""
    return {"peak": np.max(np.abs(tau), axis=0).tolist(), "rms": np.sqrt(np.mean(tau**2, axis=0)).tolist()}
