"""The motion a 3-RRR's servos follow, as data and as CSV (no MuJoCo import here)."""

from __future__ import annotations

import numpy as np

SAMPLES = 2001


def motion(spec, design: str, samples: int = SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,) s, platform pose q (N, 3)): the momentum-preserving plan for the trajectory design, else the
    verification motion of `balance.trajectory` (phi interpolated)."""
    from mechsyn.balance.counterrotation import trajectory_of
    from mechsyn.model.three_rrr import ThreeRRRModel

    if design == "trajectory":
        from mechsyn.balance.trajectory import plan

        r = plan(spec, samples=samples)
        return np.asarray(r.samples["t"]), np.column_stack([r.samples["x"], r.samples["y"], r.samples["phi"]])
    tr = trajectory_of(spec, ThreeRRRModel.from_spec(spec), samples)
    return tr.t, tr.q


def base_angles(spec, q: np.ndarray) -> np.ndarray:
    """theta_1..3 (N, 3) along poses q, continuous in time (rad)."""
    from mechsyn.model.three_rrr import ThreeRRRModel

    return np.unwrap(ThreeRRRModel.from_spec(spec).joint_angles(q)[:, :3], axis=0)


def feedforward(spec, design: str, samples: int = SAMPLES) -> dict[str, np.ndarray]:
    """The base joints along the motion the `design`'s servos follow (`motion`): {"t" (N,) s, "theta" (N, 3)
    rad, "rate" (N, 3) rad/s, "torque" (N, 3) N m of the design, "torque_original" (N, 3) N m of the original
    mechanism along the same motion}. The torques are mechsyn's inverse dynamics (`mechsyn.balance.cost`): the
    servos' feed-forward, so their feedback only corrects what MuJoCo does differently."""
    if design == "trajectory":
        from mechsyn.balance.trajectory import plan

        r = plan(spec, samples=samples).samples
        q = np.column_stack([r["x"], r["y"], r["phi"]])
    else:
        from mechsyn.balance.counterrotation import counterrotation, trajectory_of
        from mechsyn.model.three_rrr import ThreeRRRModel

        tr = trajectory_of(spec, ThreeRRRModel.from_spec(spec), samples)
        q = tr.q
        if design == "counterrotation":
            r = counterrotation(spec, samples=samples).samples
        else:
            r = {"t": tr.t, **_original_torques(spec, tr)}
    t = np.asarray(r["t"], float)
    theta = base_angles(spec, q)
    if design == "original":
        torque = original = np.asarray(r["torque_original"], float)
    else:  # the results' series are per actuator: (3, N)
        torque, original = np.asarray(r["torque"], float).T, np.asarray(r["torque_original"], float).T
    return {"t": t, "theta": theta, "rate": base_rates(t, theta), "torque": torque, "torque_original": original}


def _original_torques(spec, tr) -> dict[str, np.ndarray]:
    """{"torque_original": (N, 3)} of the unbalanced mechanism along the pose trajectory `tr`."""
    from mechsyn.balance.cost import original_parameters
    from mechsyn.balance.torques import torque_basis
    from mechsyn.kinematics import leg_motion
    from mechsyn.model.three_rrr import ThreeRRRModel

    model = ThreeRRRModel.from_spec(spec)
    return {"torque_original": torque_basis(model, tr, leg_motion(model, tr)).torques(original_parameters(model))}


def base_rates(t: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """d theta / dt (N, 3) of sampled base angles (rad/s): second-order differences (one-sided at the ends),
    the velocity servos' targets."""
    return np.gradient(theta, t, axis=0, edge_order=2)


def joint_csv(spec, design: str, samples: int = SAMPLES) -> str:
    """CSV text: t (s), theta1..theta3 (rad, absolute: the position servos' targets), rate1..rate3 (rad/s: the
    velocity servos' targets), torque1..torque3 (N m: the motors' feed-forward) of the exported model."""
    ff = feedforward(spec, design, samples)
    t, th, rate, tau = ff["t"], ff["theta"], ff["rate"], ff["torque"]
    lines = ["t,theta1,theta2,theta3,rate1,rate2,rate3,torque1,torque2,torque3"] + [
        ",".join(repr(float(v)) for v in (t[k], *th[k], *rate[k], *tau[k])) for k in range(len(t))]
    return "\n".join(lines) + "\n"
