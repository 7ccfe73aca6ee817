"""The motion a 3-RRR's servos follow, as data and as CSV (no MuJoCo import here)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from mechsyn.balance.counterrotation import BalanceSettings
    from mechsyn.model.three_rrr import ThreeRRRModel

SAMPLES = 2001


@dataclass(frozen=True)
class Feedforward:
    """The motion a design's servos follow: t (N,) s, the platform pose q (N, 3) (m, m, rad) and the base
    joints along it: theta (N, 3) rad (absolute), rate (N, 3) rad/s, torque (N, 3) N m of the design and
    torque_original (N, 3) N m of the original mechanism along the same motion."""

    t: np.ndarray
    q: np.ndarray
    theta: np.ndarray
    rate: np.ndarray
    torque: np.ndarray
    torque_original: np.ndarray


def motion(
    model: ThreeRRRModel, settings: BalanceSettings, design: str, samples: int = SAMPLES
) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,) s, platform pose q (N, 3) m, m, rad): the momentum-preserving plan for the trajectory design,
    else the verification motion of the settings' trajectory (phi interpolated)."""
    from mechsyn.balance.counterrotation import trajectory_of

    if design == "trajectory":
        from mechsyn.balance.trajectory import plan

        s = plan(model, settings, samples=samples).samples
        return np.asarray(s.t), np.column_stack([s.x, s.y, s.phi])
    tr = trajectory_of(model, settings, samples)
    return tr.t, tr.q


def base_angles(model: ThreeRRRModel, q: np.ndarray) -> np.ndarray:
    """theta_1..3 (N, 3) along poses q (N, 3), continuous in time (rad)."""
    return np.unwrap(model.joint_angles(q)[:, :3], axis=0)


def feedforward(model: ThreeRRRModel, settings: BalanceSettings, design: str, samples: int = SAMPLES) -> Feedforward:
    """The base joints along the motion the `design`'s servos follow (`motion`). The torques are mechsyn's
    inverse dynamics (`mechsyn.balance.cost`): the servos' feed-forward, so their feedback only corrects what
    MuJoCo does differently."""
    from mechsyn.balance.counterrotation import counterrotation, trajectory_of

    if design == "trajectory":
        from mechsyn.balance.trajectory import plan

        planned = plan(model, settings, samples=samples).samples
        t, q = np.asarray(planned.t, float), np.column_stack([planned.x, planned.y, planned.phi])
        torque, original = _per_sample(planned.torque), _per_sample(planned.torque_original)
    else:
        tr = trajectory_of(model, settings, samples)
        t, q = np.asarray(tr.t, float), tr.q
        if design == "counterrotation":
            verified = counterrotation(model, settings, samples=samples).samples
            torque, original = _per_sample(verified.torque), _per_sample(verified.torque_original)
        else:
            torque = original = _original_torques(model, tr)
    theta = base_angles(model, q)
    return Feedforward(t=t, q=q, theta=theta, rate=base_rates(t, theta), torque=torque, torque_original=original)


def _per_sample(rows: list[list[float]]) -> np.ndarray:
    """A result's torque series, one row per actuator (3, N), as one row per sample (N, 3)."""
    return np.asarray(rows, float).T


def _original_torques(model: ThreeRRRModel, tr) -> np.ndarray:
    """The torques (N, 3) N m of the unbalanced mechanism along the pose trajectory `tr`."""
    from mechsyn.balance.cost import original_parameters
    from mechsyn.balance.torques import torque_basis
    from mechsyn.kinematics import leg_motion

    return np.asarray(torque_basis(model, tr, leg_motion(model, tr)).torques(original_parameters(model)), float)


def base_rates(t: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """d theta / dt (N, 3) of sampled base angles (rad/s): second-order differences (one-sided at the ends),
    the velocity servos' targets."""
    return np.gradient(theta, t, axis=0, edge_order=2)


def joint_csv(ff: Feedforward) -> str:
    """CSV text of a `feedforward`: t (s), theta1..theta3 (rad, absolute: the position servos' targets),
    rate1..rate3 (rad/s: the velocity servos' targets), torque1..torque3 (N m: the motors' feed-forward)."""
    t, th, rate, tau = ff.t, ff.theta, ff.rate, ff.torque
    lines = ["t,theta1,theta2,theta3,rate1,rate2,rate3,torque1,torque2,torque3"] + [
        ",".join(repr(float(v)) for v in (t[k], *th[k], *rate[k], *tau[k])) for k in range(len(t))
    ]
    return "\n".join(lines) + "\n"
