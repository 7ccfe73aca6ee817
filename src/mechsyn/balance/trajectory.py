"""Reactionless motion without counter-rotations: a momentum-preserving platform orientation.
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#a-momentum-preserving-motion).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mechsyn.balance.counterrotation import LAYOUT, BalanceSettings, BalancedDesign, LegResult, balanced, path_of

# the annotations of BalancedDesign's fields, for pydantic 2.6, which resolves an inherited dataclass's fields in
# the subclass's module (the result schemas); newer pydantic resolves them where they are written
from mechsyn.balance.cost import BalancingCost  # noqa: F401
from mechsyn.balance.design import PlatformReplacement, Verdict  # noqa: F401
from mechsyn.balance.gravity import VerticalPlane  # noqa: F401
from mechsyn.balance.optimization import Optimization  # noqa: F401
from mechsyn.balance.design import arm_warnings, original_bodies, platform_replacement, verdict
from mechsyn.balance.cost import cost
from mechsyn.balance.gravity import vertical_plane
from mechsyn.balance.shaking import shaking
from mechsyn.balance.torques import torque_basis
from mechsyn.errors import AnalysisError
from mechsyn.kinematics import (
    SINGULAR_SIN,
    Path,
    PoseTrajectory,
    Rows,
    Series,
    joint_pose_jacobian,
    leg_motion,
    pose_text,
    pose_trajectory,
)
from mechsyn.model.three_rrr import ThreeRRRModel
from mechsyn.schema.models import Spec

COND_LIMIT = 1e-6  # |G_phi| relative to its scale below which phi cannot hold the invariant


@dataclass(frozen=True)
class Invariant:
    """The momentum invariant G = sum_i (A_i theta_i + D_i theta_(i+3)) + dI phi (kg m^2 rad) held at C."""

    C: float
    weights_A: list[float]
    weights_D: list[float]
    platform_inertia_correction: float  # dI: the platform's inertia minus its three point masses' (kg m^2)


@dataclass(frozen=True)
class PlannedShaking:
    """The planned motion's shaking moment (N m) and force (N) against the normal motion's (phi interpolated),
    `ratio` of the moments, over `samples` samples."""

    shaking_moment_max: float
    normal_shaking_moment_max: float
    ratio: float
    shaking_force_max: float
    normal_shaking_force_max: float
    unbalanced_shaking_moment_max: float
    samples: int


@dataclass(frozen=True)
class TrajectorySamples:
    """The planned motion's time series: t (s); the platform pose x, y (m), phi (rad) and the normal motion's
    phi (rad); the joint angles (rad) and rates (rad/s), 6 rows over t (theta_1..3 absolute, theta_4..6
    relative); the shaking moment (N m) and force (N) of the planned and the normal motion; the actuator torques
    (N m, 3 rows) without gravity and the holding torques in a vertical plane, balanced and original."""

    t: Series
    x: Series
    y: Series
    phi: Series
    phi_normal: Series
    theta: Rows
    theta_rate: Rows
    shaking_moment: Series
    normal_shaking_moment: Series
    shaking_force: Series
    normal_shaking_force: Series
    torque: Rows
    torque_original: Rows
    gravity_torque: Rows
    gravity_torque_original: Rows


@dataclass(frozen=True, kw_only=True)
class TrajectoryResult(BalancedDesign):
    """`mechsyn balance --method trajectory`: the balanced design without rotors and the momentum-preserving
    motion (the invariant held and its drift, the end orientation (rad), the shaking it leaves against the
    normal motion's)."""

    invariant: Invariant
    invariant_drift: float
    phi_end: float
    verification: PlannedShaking
    samples: TrajectorySamples


def _angles(model: ThreeRRRModel, q: np.ndarray, prev: np.ndarray | None) -> np.ndarray:
    th = model.joint_angles(q[None])[0]
    if prev is not None:  # continuous branch: the 2 pi representative nearest the previous sample
        th = prev + np.angle(np.exp(1j * (th - prev)))
    return th


def _pose_text(t: float, q) -> str:
    return f"t = {t:.6g} s, pose {pose_text(q)}"


def continuation(
    model: ThreeRRRModel, weights: np.ndarray, dI: float, u: np.ndarray, t: np.ndarray, path: Path, phi0: float
) -> tuple[np.ndarray, np.ndarray, float]:
    """phi(u_k) holding G = C (C at u_0, phi0); returns (phi (N,), theta (N, 6), C)."""
    p, dp, _ = path.at(u)
    N = len(u)
    phi = np.empty(N)
    theta = np.empty((N, 6))
    scale = float(np.sum(np.abs(weights))) + abs(dI)
    prev, slope, C = None, 0.0, 0.0
    for k in range(N):
        guess = phi0 if k == 0 else phi[k - 1] + slope * (u[k] - u[k - 1])
        q = np.array([p[k, 0], p[k, 1], guess])
        for it in range(30):
            try:
                th = _angles(model, q, prev)
            except AnalysisError as exc:
                raise AnalysisError(
                    f"the planned motion leaves the workspace: {exc}; at {_pose_text(t[k], q)}"
                ) from None
            sins = np.abs(np.sin(th[3:]))
            if np.any(sins < SINGULAR_SIN):
                leg = int(np.argmin(sins))
                raise AnalysisError(
                    f"the planned motion reaches a singularity (leg {leg + 1} stretched or folded, "
                    f"|sin theta_{leg + 4}| = {sins[leg]:.2e}) at {_pose_text(t[k], q)}"
                )
            J = joint_pose_jacobian(model, q[None], th[None])[0]
            grad = weights @ J + np.array([0.0, 0.0, dI])
            G = float(weights @ th + dI * q[2])
            if k == 0:
                C = G
                break
            if abs(grad[2]) < COND_LIMIT * scale:
                raise AnalysisError(
                    f"the invariant can no longer be held by turning the platform (dG/dphi = "
                    f"{grad[2]:.2e}) at {_pose_text(t[k], q)}"
                )
            if abs(G - C) <= 1e-14 * scale * (1.0 + float(np.max(np.abs(th)))):
                break  # the invariant holds to round-off
            q[2] -= (G - C) / grad[2]
        else:
            raise AnalysisError(f"phi did not converge along the path at {_pose_text(t[k], q)}")
        if k > 0:
            th = _angles(model, q, prev)
        phi[k], theta[k], prev = q[2], th, th
        J = joint_pose_jacobian(model, q[None], th[None])[0]
        grad = weights @ J + np.array([0.0, 0.0, dI])
        slope = -float(grad[:2] @ dp[k]) / grad[2]
    return phi, theta, C


def plan(model: ThreeRRRModel | Spec, settings: BalanceSettings | None = None, samples: int = 401) -> TrajectoryResult:
    """Momentum-preserving phi along balance.trajectory, verified by inverse dynamics (the module's theory page).

    Parameters
    ----------
    model : ThreeRRRModel or Spec
        The 3rrr (`ThreeRRRModel.from_spec`, built once), or a 3rrr spec, which gives the settings too.
    settings : BalanceSettings, optional
        The parallelograms and the trajectory's translation (`BalanceSettings.of(spec)`).
    samples : int
        Samples of the planned motion.

    Returns
    -------
    TrajectoryResult
        The planned phi(t) (rad), the shaking force (N) and moment (N m) along it, the actuator torques
        (N m) and the holding torques in a vertical plane.

    Raises
    ------
    AnalysisError
        A spec of another type, or a motion the legs cannot follow."""
    model, settings, legs = balanced(model, settings)
    tr = settings.trajectory
    if tr is None:
        raise AnalysisError("balance.trajectory: missing: give {from, to, phi, duration} (and optional waypoints)")
    pr = platform_replacement(model)
    size = float(np.max(np.abs(model.platform)))
    if math.hypot(*pr.com_offset) > 1e-9 * size:
        raise AnalysisError(
            f"mechanism.platform.com: the platform COM is {math.hypot(*pr.com_offset):.3g} m from the "
            "centroid of its joints, so the mechanism's COM moves and no orientation law removes "
            "the shaking force"
        )
    weights = np.array([leg.coefficients.A for leg in legs] + [leg.coefficients.D for leg in legs])
    dI = model.platform_inertia - pr.inertia_point_masses
    path, phi_start, phi_normal_end = path_of(tr, float(model.home[2]))
    t = np.linspace(0.0, tr.duration, samples)
    u, du, ddu = path.time_law(t, tr.duration)
    phi_u, theta, C = continuation(model, weights, dI, u, t, path, phi_start)

    p, dp, ddp = path.at(u)
    q = np.column_stack([p, phi_u])
    J = joint_pose_jacobian(model, q, theta)
    G_q = np.einsum("j,njk->nk", weights, J) + np.array([0.0, 0.0, dI])
    dphi = -np.einsum("nk,nk->n", G_q[:, :2], dp) / G_q[:, 2]
    # second derivative of G along u with phi'' = 0, from the loop-closure acceleration formula
    probe = leg_motion(
        model, PoseTrajectory(u, q, np.column_stack([dp, dphi]), np.column_stack([ddp, np.zeros_like(u)]))
    )
    G0 = probe.ddth1 @ weights[:3] + probe.ddth2 @ weights[3:]
    ddphi = -G0 / G_q[:, 2]
    planned = PoseTrajectory(
        t,
        q,
        np.column_stack([dp, dphi]) * du[:, None],
        np.column_stack([ddp, ddphi]) * du[:, None] ** 2 + np.column_stack([dp, dphi]) * ddu[:, None],
    )
    normal = pose_trajectory(path, phi_start, phi_normal_end, tr.duration, samples)
    phi_n = normal.q[:, 2]
    physical = [leg.physical for leg in legs]
    motion = leg_motion(model, planned)
    F, M = shaking(model, physical, [[], [], []], planned, motion)
    try:
        motion_n = leg_motion(model, normal)
    except AnalysisError as exc:
        raise AnalysisError(f"the normal comparison motion (phi interpolated) fails: {exc}") from None
    Fn, Mn = shaking(model, physical, [[], [], []], normal, motion_n)
    F0, M0 = shaking(model, [original_bodies(model, i) for i in range(3)], [[], [], []], planned, motion)
    theta_all = np.column_stack([motion.th1, motion.th2])
    G_all = theta_all @ weights + dI * q[:, 2]
    m, mn = np.abs(M), np.abs(Mn)
    verification = PlannedShaking(
        shaking_moment_max=float(m.max()),
        normal_shaking_moment_max=float(mn.max()),
        ratio=float(m.max() / mn.max()) if mn.max() > 0 else 0.0,
        shaking_force_max=float(np.linalg.norm(F, axis=1).max()),
        normal_shaking_force_max=float(np.linalg.norm(Fn, axis=1).max()),
        unbalanced_shaking_moment_max=float(np.abs(M0).max()),
        samples=samples,
    )
    rates = np.column_stack([motion.dth1, motion.dth2])
    costs, tau, tau0 = cost(model, legs, [[], [], []], torque_basis(model, planned, motion))
    plane, hold, hold0 = vertical_plane(model, physical, planned, motion, tau, tau0)
    # the plan accounts for the platform's inertia; its COM offset was refused above
    judged = verdict(None, verification.ratio, "shaking moment, planned/normal motion")
    warnings = ([] if judged.reactionless else [f"not reactionless: {judged.reason}"]) + arm_warnings(model, legs)
    return TrajectoryResult(
        mechanism=model.name,
        method="trajectory",
        layout=LAYOUT,
        legs=[LegResult.of(leg, []) for leg in legs],
        platform_replacement=pr,
        verdict=judged,
        added_mass=float(sum(leg.m1 + leg.m4 for leg in legs)),
        invariant=Invariant(C, weights[:3].tolist(), weights[3:].tolist(), dI),
        invariant_drift=float(np.max(np.abs(G_all - C))),
        phi_end=float(q[-1, 2]),
        verification=verification,
        cost=costs,
        gravity=plane,
        warnings=warnings,
        samples=TrajectorySamples(
            **{
                "t": t.tolist(),
                "x": q[:, 0].tolist(),
                "y": q[:, 1].tolist(),
                "phi": q[:, 2].tolist(),
                "phi_normal": phi_n.tolist(),
                "theta": theta_all.T.tolist(),
                "theta_rate": rates.T.tolist(),
                "shaking_moment": m.tolist(),
                "normal_shaking_moment": mn.tolist(),
                "shaking_force": np.linalg.norm(F, axis=1).tolist(),
                "normal_shaking_force": np.linalg.norm(Fn, axis=1).tolist(),
                "torque": tau.T.tolist(),
                "torque_original": tau0.T.tolist(),
                "gravity_torque": hold.T.tolist(),
                "gravity_torque_original": hold0.T.tolist(),
            }
        ),
    )
