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
    print(f"balance --method counterrotation (401 samples): {t * 1e3:.0f} ms; shaking ratio {r.verification.ratio:.2e}")
    t, r = timed(lambda: mechsyn.plan_trajectory(rrr))
    print(
        f"balance --method trajectory (401 samples): {t * 1e3:.0f} ms; moment ratio {r.verification.ratio:.2e}, "
        f"invariant drift {r.invariant_drift:.1e}"
    )
    eqs = mechsyn.equilibria(rpr).equilibria
    pose = lambda e: [e.pose.x, e.pose.y, e.pose.phi]
    import numpy as np

    q0, qd0 = pose(eqs[0]), [0.3, 0.1, 0.5]
    t, r = timed(lambda: mechsyn.simulate(rpr, q0, qd0, 5.0), 5)
    scipy_simulate(rpr, np.array(q0), np.array(qd0), 0.1)  # warm: the first call imports scipy.integrate
    t0, Y0 = timed(lambda: scipy_simulate(rpr, np.array(q0), np.array(qd0), 5.0), 1)
    diff = float(np.max(np.abs(np.array(r.q) - Y0[:, :3])))
    print(
        f"simulate 5 s free motion (DOP853, rtol 1e-10): {t * 1e3:.1f} ms (goal <= 50 ms; scipy's solve_ivp on the "
        f"numpy right-hand side {t0 * 1e3:.0f} ms, {t0 / t:.0f}x; largest difference of the poses {diff:.1e}); energy "
        f"drift {r.energy_drift:.1e}"
    )
    mechsyn.control(rpr, pose(eqs[0]), pose(eqs[2]), [0, 1, 2], 0.5)  # warm: the first call imports scipy.integrate
    for legs in ([0, 1, 2], [0, 1], [0]):
        t, r = timed(lambda: mechsyn.control(rpr, pose(eqs[0]), pose(eqs[2]), legs, 2.0), 3)
        t0, _ = timed(lambda: scipy_control(rpr, pose(eqs[0]), pose(eqs[2]), legs, matrix_law), 1)
        t1, end = timed(lambda: scipy_control(rpr, pose(eqs[0]), pose(eqs[2]), legs, float_law), 1)
        diff = float(np.max(np.abs(np.array(r.q[-1]) - end)))
        names = ",".join(f"A{i + 1}" for i in legs)
        print(
            f"control {names} eq 0 -> 2 over 2 s: {t * 1e3:.1f} ms (scipy's solve_ivp on the Python float law: "
            f"{t1 * 1e3:.0f} ms, {t1 / t:.0f}x, final poses {diff:.1e} apart; on the numpy matrix-form law: "
            f"{t0 * 1e3:.0f} ms, {t0 / t:.0f}x); final error "
            f"{r.final_error.position:.2e} m, "
            f"{r.final_error.angle:.2e} rad ({r.status})"
        )


def scipy_simulate(spec, q0, qd0, duration):
    """The same free motion by scipy's solve_ivp (DOP853) on the numpy float right-hand side (tests/oracles):
    the code the core's integrator replaced. Returns the sampled states (501, 7)."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from mechsyn.dynamics.simulate import tolerances
    from mechsyn.model.spring_rpr import SpringRPRModel
    from tests.oracles.dynamics_numpy import scalar_rhs

    model = SpringRPRModel.from_spec(spec)
    rtol, atol = tolerances(spec, None, None)
    f = scalar_rhs(model, lambda t: np.zeros(3))
    sol = solve_ivp(
        f,
        (0.0, duration),
        np.concatenate([q0, qd0, [0.0]]),
        method="DOP853",
        t_eval=np.linspace(0.0, duration, 501),
        rtol=rtol,
        atol=atol,
    )
    return sol.y.T


def scipy_control(spec, q0, q1, legs, law_of):
    """The same transfer by scipy's solve_ivp (DOP853) on a numpy law (tests/oracles): `law_of(model, kind, legs,
    y0, y1, angular, duration, kp, kd)` -> law(t, q, qd) -> (u, q''). The final pose."""
    import numpy as np
    from scipy.integrate import solve_ivp

    from mechsyn.dynamics.control import default_outputs, output
    from mechsyn.dynamics.simulate import tolerances
    from mechsyn.model.spring_rpr import SpringRPRModel

    model = SpringRPRModel.from_spec(spec)
    rtol, atol = tolerances(spec, None, None)
    kind, duration = default_outputs(len(legs)), 2.0
    omega = 8.0 / duration
    zero = np.zeros(3)
    y0, _, _, angular = output(model, kind, legs, np.asarray(q0, float), zero)
    y1 = output(model, kind, legs, np.asarray(q1, float), zero)[0]
    law = law_of(model, kind, legs, y0, y1, angular, duration, omega**2, 2 * omega)
    sol = solve_ivp(
        lambda t, y: [*y[3:], *law(t, y[:3], y[3:])[1]],
        (0.0, 2 * duration),
        np.concatenate([q0, zero]),
        method="DOP853",
        t_eval=np.linspace(0.0, 2 * duration, 501),
        rtol=rtol,
        atol=atol,
    )
    return sol.y[:3, -1]


def float_law(model, kind, legs, y0, y1, angular, duration, kp, kd):
    from tests.oracles.dynamics_numpy import fast_law

    return fast_law(model, kind, legs, y0, y1, angular, duration, kp, kd)


def matrix_law(model, kind, legs_, y0, y1, angular, duration, kp, kd):
    import numpy as np

    from tests.oracles.dynamics_numpy import accelerations, control_law

    law = control_law(model, kind, legs_, y0, y1, angular, duration, kp, kd)

    def f(t, q, qd):
        u = law(t, np.asarray(q), np.asarray(qd))
        full = np.zeros(3)
        full[legs_] = u
        return u, accelerations(model, np.asarray(q), np.asarray(qd), full).tolist()

    return f


if __name__ == "__main__":
    main()
