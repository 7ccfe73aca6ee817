"""Shaking force and moment on the base, from explicit body accelerations.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#shaking-force-and-moment).
"""

from __future__ import annotations

import numpy as np

from mechsyn.balance.bodies import Body, Rotor
from mechsyn.kinematics import LegMotion, PoseTrajectory
from mechsyn.model.geometry import perp, rot
from mechsyn.model.three_rrr import ThreeRRRModel


def shaking(
    model: ThreeRRRModel, legs: list[list[Body]], rotors: list[list[Rotor]], traj: PoseTrajectory, motion: LegMotion
) -> tuple[np.ndarray, np.ndarray]:
    """(dP/dt (N, 2) in N, dH/dt about the world origin (N,) in N m) of legs + real platform + rotors.

    `legs[i]` are the physical bodies of leg i (no platform share: the real platform is added here)."""
    b1, b2 = motion.vectors()
    w1, w2 = motion.dth1, motion.dth1 + motion.dth2
    dw1, dw2 = motion.ddth1, motion.ddth1 + motion.ddth2
    N = len(traj.t)
    F = np.zeros((N, 2))
    M = np.zeros(N)
    for i in range(3):
        o = model.base[i]
        e1, e2, n1, n2 = b1[:, i], b2[:, i], perp(b1[:, i]), perp(b2[:, i])
        for b in legs[i]:
            al, be = b.com
            r = o + al * e1 + be * e2
            a = al * (dw1[:, i, None] * n1 - w1[:, i, None] ** 2 * e1) + be * (
                dw2[:, i, None] * n2 - w2[:, i, None] ** 2 * e2
            )
            F += b.mass * a
            M += b.mass * (r[:, 0] * a[:, 1] - r[:, 1] * a[:, 0])
            M += b.inertia * (dw1[:, i] if b.frame == "proximal" else dw2[:, i])
        for rt in rotors[i]:
            M += rt.inertia * rt.gear_ratio * (dw1[:, i] if rt.geared_to == "proximal" else dw2[:, i])
    c = np.einsum("nij,j->ni", rot(traj.q[:, 2]), model.platform_com)
    rc = traj.q[:, :2] + c
    ac = traj.qdd[:, :2] + traj.qdd[:, 2:3] * perp(c) - traj.qd[:, 2:3] ** 2 * c
    F += model.platform_mass * ac
    M += model.platform_mass * (rc[:, 0] * ac[:, 1] - rc[:, 1] * ac[:, 0]) + model.platform_inertia * traj.qdd[:, 2]
    return F, M
