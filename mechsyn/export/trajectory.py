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


def joint_csv(spec, design: str, samples: int = SAMPLES) -> str:
    """CSV text: t (s), theta1..theta3 (rad, absolute: the servo targets of the exported model)."""
    t, q = motion(spec, design, samples)
    th = base_angles(spec, q)
    lines = ["t,theta1,theta2,theta3"] + [",".join(repr(float(v)) for v in (t[k], *th[k])) for k in range(len(t))]
    return "\n".join(lines) + "\n"
