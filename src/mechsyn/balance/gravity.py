"""Gravity on a 3-RRR in a vertical plane: the potential energy and the static actuator torques that hold it.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#gravity).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mechsyn.balance.bodies import Body
from mechsyn.kinematics import LegMotion, PoseTrajectory, joint_pose_jacobian
from mechsyn.model.geometry import perp, rot
from mechsyn.model.three_rrr import ThreeRRRModel


def first_moments(bodies: list[Body]) -> tuple[float, float]:
    """(S1, S2) = (sum m alpha, sum m beta) of one leg's bodies (kg m)."""
    return (float(sum(b.mass * b.com[0] for b in bodies)), float(sum(b.mass * b.com[1] for b in bodies)))


def potential(
    model: ThreeRRRModel, legs: list[list[Body]], traj: PoseTrajectory, motion: LegMotion, g: np.ndarray
) -> np.ndarray:
    """U(t) (N,) in J: -g . (sum of m p over every leg body and the platform), from explicit positions."""
    b1, b2 = motion.vectors()  # (N, 3, 2)
    U = np.zeros(len(traj.t))
    for i, bodies in enumerate(legs):
        for b in bodies:
            p = model.base[i] + b.com[0] * b1[:, i] + b.com[1] * b2[:, i]
            U -= b.mass * (p @ g)
    c = traj.q[:, :2] + np.einsum("nij,j->ni", rot(traj.q[:, 2]), model.platform_com)
    return U - model.platform_mass * (c @ g)


def holding_torques(
    model: ThreeRRRModel, legs: list[list[Body]], traj: PoseTrajectory, motion: LegMotion, g: np.ndarray
) -> np.ndarray:
    """tau (N, 3) in N m, positive counter-clockwise on the proximal links: the static actuator torques that
    hold the mechanism against gravity g (2,) at each pose of `traj` (the module's theory page). `legs`: each leg's
    own bodies (the platform is added as the rigid body of the model)."""
    theta = np.column_stack([motion.th1, motion.th2])
    J = joint_pose_jacobian(model, traj.q, theta)  # (N, 6, 3)
    b1, b2 = motion.vectors()
    f = np.zeros((len(traj.t), 3))
    for i, bodies in enumerate(legs):
        S1, S2 = first_moments(bodies)
        g1 = -S1 * (perp(b1[:, i]) @ g)
        g2 = -S2 * (perp(b2[:, i]) @ g)
        f += (g1 + g2)[:, None] * J[:, i, :] + g2[:, None] * J[:, i + 3, :]
    c = np.einsum("nij,j->ni", rot(traj.q[:, 2]), model.platform_com)
    m = model.platform_mass
    f[:, :2] -= m * g
    f[:, 2] -= m * (perp(c) @ g)
    return np.linalg.solve(np.transpose(J[:, :3, :], (0, 2, 1)), f[..., None])[..., 0]


ROUND_OFF = 1e-9  # a balanced design's holding torque below this x the original's peak is zero to round-off


@dataclass(frozen=True)
class VerticalPlane:
    """The mechanism in a vertical plane (gravity `g`, m/s^2, in the mechanism plane) along the trajectory:
    per actuator the peak static torque (N m) that holds the original and the balanced design up, and the
    peak of the inverse dynamics under gravity (the inertia torques plus those). `statically_balanced`: the
    balanced design's holding torques are zero to round-off (below ROUND_OFF x the original's peak)."""

    g: list[float]
    peak_original: list[float]
    peak_balanced: list[float]
    ratio: float
    peak_with_dynamics_original: list[float]
    peak_with_dynamics_balanced: list[float]
    statically_balanced: bool
    note: str


def vertical_plane(
    model: ThreeRRRModel,
    balanced: list[list[Body]],
    traj: PoseTrajectory,
    motion: LegMotion,
    tau: np.ndarray,
    tau0: np.ndarray,
    g: tuple[float, float] | None = None,
) -> tuple[VerticalPlane, np.ndarray, np.ndarray]:
    """(summary, holding torques of the balanced design (N, 3), of the original (N, 3)); `tau`, `tau0`: the
    two designs' inertia torques along the same motion (N m); `g` (m/s^2) defaults to the spec's gravity."""
    from mechsyn.balance.design import original_bodies

    gv = np.asarray(model.gravity if g is None else g, float)
    hold = holding_torques(model, balanced, traj, motion, gv)
    hold0 = holding_torques(model, [original_bodies(model, i) for i in range(3)], traj, motion, gv)
    peak, peak0 = np.max(np.abs(hold), axis=0), np.max(np.abs(hold0), axis=0)
    ratio = float(peak.max() / peak0.max()) if peak0.max() > 0 else 0.0
    zero = bool(peak.max() <= ROUND_OFF * peak0.max())
    note = (
        "each leg's COM, platform share included, sits at its base joint, so the mechanism's COM does not move: "
        "balanced for shaking forces, it is statically balanced too, and holds itself up in a vertical plane with "
        "no actuator torque"
        if zero
        else "the balanced design still needs torque to hold itself up: its leg COMs are not at the base joints"
    )
    summary = VerticalPlane(
        g=gv.tolist(),
        peak_original=peak0.tolist(),
        peak_balanced=peak.tolist(),
        ratio=ratio,
        peak_with_dynamics_original=np.max(np.abs(tau0 + hold0), axis=0).tolist(),
        peak_with_dynamics_balanced=np.max(np.abs(tau + hold), axis=0).tolist(),
        statically_balanced=zero,
        note=note,
    )
    return summary, hold, hold0
