"""Kinematics of the 3-RRR along a platform trajectory: closed-loop inverse kinematics with joint
rates and accelerations from the loop-closure Jacobians (no finite differences).
Theory: [theory/balancing.md](../../docs/theory/balancing.md#leg-kinematics).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mechsyn.errors import AnalysisError
from mechsyn.model.geometry import perp, rot
from mechsyn.model.three_rrr import ThreeRRRModel

SINGULAR_SIN = 1e-3  # |sin th2| below this: a leg is (nearly) stretched or folded
Series = list[float]  # one value per time sample of a motion
Rows = list[list[float]]  # rows (one per joint or actuator), each one value per time sample


def quintic(t: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rest-to-rest time law s(t) = 10 u^3 - 15 u^4 + 6 u^5 (u = t/T) and its first two derivatives."""
    u = np.clip(np.asarray(t, float) / T, 0.0, 1.0)
    s = u**3 * (10 - 15 * u + 6 * u * u)
    ds = 30 * u**2 * (1 - u) ** 2 / T
    dds = 60 * u * (1 - u) * (1 - 2 * u) / T**2
    return s, ds, dds


@dataclass(frozen=True)
class PoseTrajectory:
    """Platform pose q = (x, y, phi) and its time derivatives at times t."""

    t: np.ndarray  # (N,)
    q: np.ndarray  # (N, 3)
    qd: np.ndarray
    qdd: np.ndarray


@dataclass(frozen=True)
class LegMotion:
    """Joint angles, rates and accelerations (N, 3) of the three legs, plus the unit vectors."""

    th1: np.ndarray
    th2: np.ndarray
    dth1: np.ndarray
    dth2: np.ndarray
    ddth1: np.ndarray
    ddth2: np.ndarray

    def vectors(self) -> tuple[np.ndarray, np.ndarray]:
        """b1, b2: (N, 3, 2)."""
        a2 = self.th1 + self.th2
        return (np.stack([np.cos(self.th1), np.sin(self.th1)], -1), np.stack([np.cos(a2), np.sin(a2)], -1))


def leg_motion(model: ThreeRRRModel, traj: PoseTrajectory) -> LegMotion:
    """Closed-loop inverse kinematics along `traj`; AnalysisError where a leg cannot reach or is singular."""
    try:
        theta = model.joint_angles(traj.q)
    except AnalysisError as exc:
        bad = _first_unreachable(model, traj.q)
        raise AnalysisError(f"{exc} at t = {traj.t[bad]:.6g} s, pose {pose_text(traj.q[bad])}") from None
    th1, th2 = theta[:, :3], theta[:, 3:]
    sin2 = np.abs(np.sin(th2))
    if np.any(sin2 < SINGULAR_SIN):
        n, leg = np.argwhere(sin2 < SINGULAR_SIN)[0]
        raise AnalysisError(
            f"leg {leg + 1} is singular (stretched or folded: |sin theta_{leg + 4}| = "
            f"{sin2[n, leg]:.2e}) at t = {traj.t[n]:.6g} s, pose {pose_text(traj.q[n])}"
        )
    l1, l2 = model.l1, model.l2
    b1 = np.stack([np.cos(th1), np.sin(th1)], -1)
    b2 = np.stack([np.cos(th1 + th2), np.sin(th1 + th2)], -1)
    r = np.einsum("nij,kj->nki", rot(traj.q[:, 2]), model.platform)  # (N, 3, 2)
    dB = traj.qd[:, None, :2] + traj.qd[:, None, 2:3] * perp(r)
    c1 = l1[:, None] * perp(b1) + l2[:, None] * perp(b2)  # column of dth1
    c2 = l2[:, None] * perp(b2)  # column of dth2
    dth1, dth2 = _solve2(c1, c2, dB)
    w2 = dth1 + dth2
    ddB = traj.qdd[:, None, :2] + traj.qdd[:, None, 2:3] * perp(r) - traj.qd[:, None, 2:3] ** 2 * r
    rhs = ddB + (l1[:, None] * dth1[..., None] ** 2) * b1 + (l2[:, None] * w2[..., None] ** 2) * b2
    ddth1, ddth2 = _solve2(c1, c2, rhs)
    return LegMotion(th1, th2, dth1, dth2, ddth1, ddth2)


def _solve2(c1: np.ndarray, c2: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Solve [c1 c2] x = b for (..., 2) columns by Cramer's rule."""
    det = c1[..., 0] * c2[..., 1] - c1[..., 1] * c2[..., 0]
    x1 = (b[..., 0] * c2[..., 1] - b[..., 1] * c2[..., 0]) / det
    x2 = (c1[..., 0] * b[..., 1] - c1[..., 1] * b[..., 0]) / det
    return x1, x2


def _first_unreachable(model: ThreeRRRModel, q: np.ndarray) -> int:
    B = model.points(q)
    d = np.linalg.norm(B - model.base, axis=-1)
    bad = (d > model.l1 + model.l2) | (d < np.abs(model.l1 - model.l2))
    idx = np.flatnonzero(bad.any(axis=1))
    return int(idx[0]) if idx.size else 0


def pose_text(q: np.ndarray) -> str:
    return f"(x = {q[0]:.6g} m, y = {q[1]:.6g} m, phi = {q[2]:.6g} rad)"


@dataclass(frozen=True)
class Path:
    """Platform position path through `points` (n, 2), parametrised by u in [0, 1] (normalised
    chord length), with its time law u(t).

    kind "spline": two points give the straight segment, more a C2 cubic spline (scipy,
    not-a-knot) through them, travelled with one quintic rest-to-rest law.  kind "polyline": straight
    segments, each travelled rest-to-rest with its own quintic law over a time share proportional to
    its length, so the platform stops at every corner (velocity and acceleration vanish there)."""

    points: np.ndarray
    kind: str = "spline"
    _u: np.ndarray = field(init=False, repr=False, compare=False)  # the knots: normalised chord length

    def __post_init__(self):
        pts = np.asarray(self.points, float)
        if len(pts) < 2:
            raise AnalysisError("a path needs at least two points")
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        if np.any(np.diff(chord) <= 0):
            raise AnalysisError("balance.trajectory.waypoints: two consecutive path points coincide")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "_u", chord / chord[-1])

    def at(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p, dp/du, d2p/du2), each (len(u), 2)."""
        u = np.asarray(u, float)
        pts, knots = self.points, self._u
        if len(pts) == 2 or self.kind == "polyline":
            k = np.clip(np.searchsorted(knots, u, side="right") - 1, 0, len(pts) - 2)
            du = knots[k + 1] - knots[k]
            d = (pts[k + 1] - pts[k]) / du[:, None]
            return pts[k] + (u - knots[k])[:, None] * d, d, np.zeros((len(u), 2))
        from scipy.interpolate import CubicSpline

        spline = CubicSpline(knots, pts, axis=0)
        return spline(u), spline.derivative(1)(u), spline.derivative(2)(u)

    def time_law(self, t: np.ndarray, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(u, du/dt, d2u/dt2) at times t for a total duration T."""
        if self.kind != "polyline" or len(self.points) == 2:
            return quintic(t, T)
        t = np.asarray(t, float)
        knots = self._u
        k = np.clip(np.searchsorted(knots * T, t, side="right") - 1, 0, len(knots) - 2)
        span = knots[k + 1] - knots[k]
        s, ds, dds = quintic((t - knots[k] * T) / (span * T), 1.0)
        return knots[k] + span * s, ds / T, dds / (T * T * span)


def pose_trajectory(path: Path, phi0: float, phi1: float, duration: float, samples: int) -> PoseTrajectory:
    """Positions along `path` with phi interpolated from phi0 to phi1 in step with the path
    parameter u, and exact first and second time derivatives."""
    t = np.linspace(0.0, duration, samples)
    u, du, ddu = path.time_law(t, duration)
    p, dp, ddp = path.at(u)
    dphi = phi1 - phi0
    q = np.column_stack([p, phi0 + u * dphi])
    qu = np.column_stack([dp, np.full_like(u, dphi)])
    quu = np.column_stack([ddp, np.zeros_like(u)])
    return PoseTrajectory(t, q, qu * du[:, None], quu * du[:, None] ** 2 + qu * ddu[:, None])


def joint_pose_jacobian(model: ThreeRRRModel, q: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """d(theta_1..6)/d(x, y, phi), (N, 6, 3), from the leg Jacobians: dB_i = [e_x, e_y, perp(r_i)] dq."""
    th1, th2 = theta[:, :3], theta[:, 3:]
    b1 = np.stack([np.cos(th1), np.sin(th1)], -1)
    b2 = np.stack([np.cos(th1 + th2), np.sin(th1 + th2)], -1)
    c1 = model.l1[:, None] * perp(b1) + model.l2[:, None] * perp(b2)
    c2 = model.l2[:, None] * perp(b2)
    r = np.einsum("nij,kj->nki", rot(q[:, 2]), model.platform)
    out = np.zeros((len(q), 6, 3))
    for col, dB in enumerate((np.broadcast_to([1.0, 0.0], r.shape), np.broadcast_to([0.0, 1.0], r.shape), perp(r))):
        x1, x2 = _solve2(c1, c2, dB)
        out[:, :3, col] = x1
        out[:, 3:, col] = x2
    return out
