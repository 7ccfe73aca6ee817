"""Benchmark: in-process times of the 3-RRR balancing and the spring 3-RPR dynamics on the shipped
specs, with the figures that say how good the results are; simulate and control against the same runs with the
numpy right-hand sides they ran before the compiled core (tests/oracles), in the same run.
Run: python benchmarks/balance_and_dynamics.py
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

import mechsyn

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the numpy oracles in tests/oracles are the baseline


def timed(fn, repeat: int = 3):
    times, out = [], None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times), out


def main() -> None:
    rrr = mechsyn.load_spec(ROOT / "specs" / "reactionless-3rrr.yaml")
    rpr = mechsyn.load_spec(ROOT / "specs" / "spring-3rpr.yaml")
    t, r = timed(lambda: mechsyn.counterrotation(rrr))
    print(f"balance --method counterrotation (401 samples): {t * 1e3:.0f} ms; shaking ratio {r.verification['ratio']:.2e}")
    t, r = timed(lambda: mechsyn.plan_trajectory(rrr))
    print(f"balance --method trajectory (401 samples): {t * 1e3:.0f} ms; moment ratio {r.verification['ratio']:.2e}, "
          f"invariant drift {r.invariant_drift:.1e}")
    eqs = mechsyn.equilibria(rpr).equilibria
    pose = lambda e: [e.pose["x"], e.pose["y"], e.pose["phi"]]
    run = lambda d: mechsyn.simulate(rpr, pose(eqs[0]), [0.3, 0.1, 0.5], d)  # noqa: E731
    t, r = timed(lambda: run(5.0), 3)
    t0, _ = timed(lambda: numpy_rhs_simulate(lambda: run(5.0)), 1)
    print(f"simulate 5 s free motion (DOP853, rtol 1e-10): {t * 1e3:.0f} ms (goal <= 50 ms; numpy right-hand side "
          f"{t0 * 1e3:.0f} ms, {t0 / t:.1f}x); energy drift {r.energy_drift:.1e}")
    mechsyn.control(rpr, pose(eqs[0]), pose(eqs[2]), [0, 1, 2], 0.5)  # warm: the first call imports scipy.integrate
    for legs in ([0, 1, 2], [0, 1], [0]):
        t, r = timed(lambda: mechsyn.control(rpr, pose(eqs[0]), pose(eqs[2]), legs, 2.0), 3)
        t0, _ = timed(lambda: matrix_law_control(rpr, pose(eqs[0]), pose(eqs[2]), legs), 1)
        t1, _ = timed(lambda: float_law_control(rpr, pose(eqs[0]), pose(eqs[2]), legs), 1)
        names = ",".join(f"A{i + 1}" for i in legs)
        print(f"control {names} eq 0 -> 2 over 2 s: {t * 1e3:.0f} ms (the Python float law: {t1 * 1e3:.0f} ms, "
              f"{t1 / t:.1f}x; the numpy matrix-form law: {t0 * 1e3:.0f} ms, {t0 / t:.1f}x); final error "
              f"{r.final_error['position']:.2e} m, "
              f"{r.final_error['angle']:.2e} rad ({r.status})")


def numpy_rhs_simulate(fn):
    """fn() with simulate's right-hand side replaced by the numpy float form (tests/oracles)."""
    from mechsyn.dynamics import simulate as sim
    from tests.oracles.dynamics_numpy import scalar_rhs

    def numpy_rhs(model):
        def f(y, u):
            return scalar_rhs(model, lambda t: u)(0.0, y)
        return f

    core, sim.simulation_rhs = sim.simulation_rhs, numpy_rhs
    try:
        return fn()
    finally:
        sim.simulation_rhs = core


def float_law_control(spec, q0, q1, legs):
    """The same run with the Python float law (tests/oracles: the hot path before the compiled core)."""
    from mechsyn.dynamics import control as ctl
    from tests.oracles.dynamics_numpy import fast_law

    core, ctl.computed_torque = ctl.computed_torque, fast_law
    try:
        return mechsyn.control(spec, q0, q1, legs, 2.0)
    finally:
        ctl.computed_torque = core


def matrix_law_control(spec, q0, q1, legs):
    """The same run with the numpy matrix-form law (control_law + accelerations) in the integrator."""
    import numpy as np

    from mechsyn.dynamics import control as ctl
    from tests.oracles.dynamics_numpy import accelerations, control_law

    def matrix_law(model, kind, legs_, y0, y1, angular, duration, kp, kd):
        law = control_law(model, kind, legs_, y0, y1, angular, duration, kp, kd)

        def f(t, q, qd):
            u = law(t, np.asarray(q), np.asarray(qd))
            full = np.zeros(3)
            full[legs_] = u
            return u, accelerations(model, np.asarray(q), np.asarray(qd), full).tolist()
        return f

    fast, ctl.computed_torque = ctl.computed_torque, matrix_law
    try:
        return mechsyn.control(spec, q0, q1, legs, 2.0)
    finally:
        ctl.computed_torque = fast


if __name__ == "__main__":
    main()
