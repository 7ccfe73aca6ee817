"""Free or actuated motion of the spring 3-RPR platform (scipy solve_ivp).

The state is (q, q', W) with W' = q'^T (Q_damping + H u) the work of damping and actuators, so
the energy balance E(t) - E(0) - W(t) = 0 can be checked at every sample; for undamped free motion
W = 0 and this is the energy drift.  Integration stops (reported, not crashed) if a spring
collapses to zero length.
"""

from __future__ import annotations

import math

from dataclasses import dataclass, field

import numpy as np

from mechsyn.dynamics.equations import simulation_rhs, total_energy
from mechsyn.errors import AnalysisError
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.spec.models import Spec
from mechsyn.statics.energy import terms

DEFAULT_RTOL, DEFAULT_ATOL = 1e-10, 1e-12


@dataclass(frozen=True)
class SimulationResult:
    mechanism: str
    start: dict
    t: list[float]
    q: list[list[float]]  # (N, 3) x, y, phi
    qdot: list[list[float]]
    u: list[list[float]]  # (N, 3) torques at A1..A3 (N m)
    energy: list[float]  # J
    energy_drift: float  # max |E - E0 - W| / E-scale
    energy_scale: float
    status: str
    settings: dict = field(default_factory=dict)


def tolerances(spec: Spec, rtol: float | None, atol: float | None) -> tuple[float, float]:
    sim = spec.analysis.simulation if spec.analysis is not None else None
    r = rtol if rtol is not None else (sim.rtol if sim is not None else DEFAULT_RTOL)
    a = atol if atol is not None else (sim.atol if sim is not None else DEFAULT_ATOL)
    return r, a


def collapse_event(model: SpringRPRModel):
    floor = 1e-9 * float(np.min(model.free_length))

    def event(t, y):
        return float(np.min(terms(model, y[:3]).l)) - floor

    event.terminal = True
    return event


def torque_function(torques=(0.0, 0.0, 0.0), profile: tuple[np.ndarray, np.ndarray] | None = None):
    """u(t) (N m at A1..A3): constant `torques`, or `profile` = (times (n,), torques (n, 3)) linearly
    interpolated and held constant outside its time span."""
    if profile is None:
        u = np.asarray(torques, float)
        return lambda t: u
    times, values = (np.asarray(a, float) for a in profile)
    if times.ndim != 1 or values.shape != (len(times), 3) or len(times) < 1:
        raise AnalysisError("a torque profile needs times (n,) and torques (n, 3)")
    if np.any(np.diff(times) <= 0):
        raise AnalysisError("the torque profile's times must increase strictly")
    return lambda t: np.array([np.interp(t, times, values[:, i]) for i in range(3)])


MAX_EVALUATIONS = 400_000  # right-hand-side evaluations of one integration (about 10 s of work)


class BudgetExceeded(Exception):
    """The integrator used up its evaluation budget at time args[0] (s)."""


def budgeted(rhs, limit: int | None = None):
    """`rhs` that raises BudgetExceeded(t) on its `limit`-th evaluation (default MAX_EVALUATIONS)."""
    limit = MAX_EVALUATIONS if limit is None else limit
    count = [0]

    def f(t, y):
        count[0] += 1
        if count[0] > limit:
            raise BudgetExceeded(t)
        total = math.fsum(y) if len(y) < 16 else float(np.sum(y))
        if not math.isfinite(total):  # the state became undefined: no step size can fix that
            raise UndefinedState(t)
        return rhs(t, y)

    return f


class UndefinedState(Exception):
    """The integrated state became infinite or NaN at time args[0] (s)."""


def undefined_message(t: float) -> str:
    return (f"the motion became undefined (an infinite or NaN state) near t = {t:.4g} s: the spec's masses, "
            "inertias and stiffnesses are too far apart for the equations of motion in double precision")


def check_inertia(model: SpringRPRModel) -> None:
    """Refuse a platform whose rotation has no inertia: the equations of motion divide by it."""
    if not model.inertia > 0:
        raise AnalysisError("mechanism.platform.inertia: the platform's inertia about its COM is 0 kg m^2, so its "
                            "rotation has no inertia and the equations of motion are undefined; give it a positive "
                            "inertia (or leave it out for a uniform plate)")


def budget_message(t: float, duration: float, limit: int | None = None) -> str:
    limit = MAX_EVALUATIONS if limit is None else limit
    return (f"the integration used its budget of {limit:,} evaluations by t = {t:.4g} s of {duration:g} s: the "
            "motion is too stiff for an explicit integrator (very large damping or stiffness against a tiny mass "
            "or inertia); shorten --duration or loosen --rtol/--atol")


def simulate(spec: Spec, q0, qd0, duration: float, torques=(0.0, 0.0, 0.0), rtol: float | None = None,
             atol: float | None = None, samples: int = 501, progress=None,
             profile: tuple[np.ndarray, np.ndarray] | None = None) -> SimulationResult:
    """Integrate from pose q0 (m, m, rad) with velocity qd0 (m/s, m/s, rad/s) under torques at A1..A3
    (N m): constant `torques`, or a `profile` (see `torque_function`).

    `progress(fraction)` is called with the integrated fraction of `duration`."""
    from scipy.integrate import solve_ivp

    model = SpringRPRModel.from_spec(spec)
    check_inertia(model)
    rtol, atol = tolerances(spec, rtol, atol)
    if not duration > 0:
        raise AnalysisError(f"duration must be > 0 s (got {duration})")
    u_of = torque_function(torques, profile)
    q0, qd0 = np.asarray(q0, float), np.asarray(qd0, float)
    if np.min(terms(model, q0).l) <= 0:
        raise AnalysisError("the start pose puts a spring at zero length")

    fast = simulation_rhs(model)

    def rhs(t, y):
        if progress is not None:
            progress(t / duration)
        return fast(y, np.asarray(u_of(t), float))

    rhs = budgeted(rhs)

    t_eval = np.linspace(0.0, duration, samples)
    # a profile's corners are not smooth: limit the step to its spacing so none is stepped over
    max_step = float(np.min(np.diff(profile[0]))) if profile is not None and len(profile[0]) > 1 else np.inf
    try:
        sol = solve_ivp(rhs, (0.0, duration), np.concatenate([q0, qd0, [0.0]]), method="DOP853", t_eval=t_eval,
                        rtol=rtol, atol=atol, events=collapse_event(model), max_step=max_step)
    except BudgetExceeded as exc:
        raise AnalysisError(budget_message(exc.args[0], duration)) from None
    except UndefinedState as exc:
        raise AnalysisError(undefined_message(exc.args[0])) from None
    if sol.status < 0:
        raise AnalysisError(f"integration failed: {sol.message}")
    status = "completed"
    if sol.status == 1:
        status = f"stopped at t = {sol.t_events[0][0]:.6g} s: a spring collapsed to zero length"
    q, qd, W = sol.y[:3].T, sol.y[3:6].T, sol.y[6]
    E = total_energy(model, q, qd)
    from mechsyn.dynamics.equations import kinetic_energy

    scale = float(max(abs(E[0]), np.max(kinetic_energy(model, q, qd)), 1e-300))
    drift = float(np.max(np.abs(E - E[0] - W)) / scale)
    return SimulationResult(
        mechanism=spec.name,
        start={"pose": q0.tolist(), "velocity": qd0.tolist()},
        t=sol.t.tolist(), q=q.tolist(), qdot=qd.tolist(), u=np.array([u_of(tk) for tk in sol.t]).tolist(),
        energy=E.tolist(), energy_drift=drift, energy_scale=scale, status=status,
        settings={"method": "DOP853", "rtol": rtol, "atol": atol, "duration": duration,
                  "torques": "profile" if profile is not None else np.asarray(torques, float).tolist(),
                  "damping": model.damping.tolist()},
    )
