"""Free or actuated motion of the spring 3-RPR platform (DOP853 in the compiled core).
Theory: [theory/dynamics.md](../../../docs/theory/dynamics.md#simulation-and-the-energy-balance).
"""

from __future__ import annotations


from dataclasses import dataclass

import numpy as np

from mechsyn import _core
from mechsyn.dynamics.equations import body, total_energy
from mechsyn.errors import AnalysisError, require_spec
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.model.summary import SpringRPRSummary, model_summary
from mechsyn.schema.models import Spec
from mechsyn.statics.energy import packed, terms

DEFAULT_RTOL, DEFAULT_ATOL = 1e-10, 1e-12


@dataclass(frozen=True)
class Start:
    """The initial state: pose (m, m, rad), velocity (m/s, m/s, rad/s), and the equilibrium it is when the
    command was given an equilibrium id."""

    pose: list[float]
    velocity: list[float]
    equilibrium: int | None = None


@dataclass(frozen=True)
class SimulationSettings:
    method: str  # the integrator
    rtol: float
    atol: float
    duration: float  # s
    torques: list[float] | str  # constant torques at A1..A3 (N m), or "profile"
    damping: list[float]  # N s/m per spring


@dataclass(frozen=True)
class SimulationResult:
    """`mechsyn simulate`: samples of the motion (t in s; q = x, y, phi in m, m, rad; its rates; the torques at
    A1..A3 in N m), the total energy and the work done on the platform (J), and the balance's drift."""

    mechanism: str
    start: Start
    t: list[float]
    q: list[list[float]]  # (N, 3) x, y, phi
    qdot: list[list[float]]
    u: list[list[float]]  # (N, 3) torques at A1..A3 (N m)
    energy: list[float]  # J, E = T + V
    work: list[float]  # J, W(t): work done on the platform by the actuators and damping since t = 0
    energy_drift: float  # max |E - E0 - W| / E-scale
    energy_scale: float
    status: str
    settings: SimulationSettings
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians
    model: SpringRPRSummary | None = None  # the resolved mechanism


def tolerances(spec: Spec | None, rtol: float | None, atol: float | None) -> tuple[float, float]:
    """The integrator's (rtol, atol): those given, else the spec's analysis.simulation, else the defaults."""
    sim = spec.analysis.simulation if spec is not None and spec.analysis is not None else None
    r = rtol if rtol is not None else (sim.rtol if sim is not None else DEFAULT_RTOL)
    a = atol if atol is not None else (sim.atol if sim is not None else DEFAULT_ATOL)
    return r, a


def model_and_tolerances(
    model: SpringRPRModel | Spec, rtol: float | None, atol: float | None
) -> tuple[SpringRPRModel, float, float]:
    """The model (built here when a spec is given, at the edge) and the integrator's tolerances (`tolerances`:
    a model alone has no analysis settings, so the defaults)."""
    if isinstance(model, SpringRPRModel):
        return (model, *tolerances(None, rtol, atol))
    spec = require_spec(model)
    return (SpringRPRModel.from_spec(spec), *tolerances(spec, rtol, atol))


def collapse_floor(model: SpringRPRModel) -> float:
    """The spring length (m) at which an integration stops: a spring has collapsed (1e-9 of the shortest free
    length)."""
    return 1e-9 * float(np.min(model.free_length))


def torque_table(torques=(0.0, 0.0, 0.0), profile: tuple[np.ndarray, np.ndarray] | None = None):
    """(times (m,), torques (m, 3)) as the core takes them: one row for constant torques."""
    if profile is None:
        return np.zeros(1), np.ascontiguousarray(np.asarray(torques, float).reshape(1, 3))
    torque_function(torques, profile)  # validates
    return (np.ascontiguousarray(profile[0], float), np.ascontiguousarray(profile[1], float))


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

# the integrator's status codes (src/core/ode.hpp)
COMPLETED, EVENT, TOO_SMALL_STEP, BUDGET, UNDEFINED, SINGULAR = 0, 1, -1, -2, -3, -4


def failure_message(status: int, t_stop: float, duration: float) -> str | None:
    """The AnalysisError text of an integration that could not go on (None when it completed or an event
    stopped it)."""
    if status == BUDGET:
        return budget_message(t_stop, duration)
    if status == UNDEFINED:
        return undefined_message(t_stop)
    if status == TOO_SMALL_STEP:
        return (
            f"integration failed at t = {t_stop:.6g} s: the step size fell below the resolution of the time "
            "(the motion is singular there)"
        )
    return None


def undefined_message(t: float) -> str:
    return (
        f"the motion became undefined (an infinite or NaN state) near t = {t:.4g} s: the spec's masses, "
        "inertias and stiffnesses are too far apart for the equations of motion in double precision"
    )


def energy_scale(model: SpringRPRModel, q: np.ndarray, qd: np.ndarray, E: np.ndarray) -> float:
    """The energy a drift is measured against (J): max(|E(0)|, the largest kinetic energy) without loads; with
    loads, whose potential -F . p depends on where the world origin is, the springs' energy at the start, the
    largest kinetic energy and the largest change of the whole potential along the motion."""
    from dataclasses import replace

    from mechsyn.dynamics.equations import kinetic_energy
    from mechsyn.statics.energy import energy

    T = kinetic_energy(model, q, qd)
    if not model.loaded:
        return float(max(abs(E[0]), np.max(T), 1e-300))
    springs = float(energy(replace(model, forces=np.zeros((2, 4)), moment=0.0), q[:1])[0])
    V = E - T
    return float(max(springs, np.max(T), np.max(np.abs(V - V[0])), 1e-300))


def check_inertia(model: SpringRPRModel) -> None:
    """Refuse a platform whose rotation has no inertia: the equations of motion divide by it."""
    if not model.inertia > 0:
        raise AnalysisError(
            "mechanism.platform.inertia: the platform's inertia about its COM is 0 kg m^2, so its "
            "rotation has no inertia and the equations of motion are undefined; give it a positive "
            "inertia (or leave it out for a uniform plate)"
        )


def budget_message(t: float, duration: float, limit: int | None = None) -> str:
    limit = MAX_EVALUATIONS if limit is None else limit
    return (
        f"the integration used its budget of {limit:,} evaluations by t = {t:.4g} s of {duration:g} s: the "
        "motion is too stiff for an explicit integrator (very large damping or stiffness against a tiny mass "
        "or inertia); shorten --duration or loosen --rtol/--atol"
    )


def simulate(
    model: SpringRPRModel | Spec,
    q0,
    qd0,
    duration: float,
    torques=(0.0, 0.0, 0.0),
    rtol: float | None = None,
    atol: float | None = None,
    samples: int = 501,
    progress=None,
    profile: tuple[np.ndarray, np.ndarray] | None = None,
) -> SimulationResult:
    """Integrate the platform's motion under torques at A1..A3 (DOP853 in the compiled core).

    Parameters
    ----------
    model : SpringRPRModel or Spec
        The mechanism (its loads and damping included), built once (`SpringRPRModel.from_spec`); or a
        spring-3rpr spec, whose model and analysis.simulation tolerances are used.
    q0 : array_like, shape (3,)
        Start pose (x, y, phi) (m, m, rad).
    qd0 : array_like, shape (3,)
        Start velocity (m/s, m/s, rad/s) of the platform frame's origin and angle.
    duration : float
        Simulated time (s).
    torques : array_like, shape (3,)
        Constant torques at A1..A3 (N m, counter-clockwise on each leg), unless `profile` is given.
    rtol, atol : float, optional
        Integrator tolerances (default the spec's analysis.simulation, else 1e-10 and 1e-12).
    samples : int
        Output samples over `duration`.
    progress : callable, optional
        Called as ``progress(fraction)`` with the integrated share of `duration`.
    profile : (ndarray, ndarray), optional
        Torques over time: times (m,) (s) and torques (m, 3) (N m), interpolated linearly and held outside.

    Returns
    -------
    SimulationResult
        Times (s), poses, velocities, torques, the energy E = T + V (J), the work of damping and torques, and
        the energy drift.

    Raises
    ------
    AnalysisError
        A spec without inertia, a non-positive duration, a start with a spring at zero length, or an
        integration that fails."""
    model, rtol, atol = model_and_tolerances(model, rtol, atol)
    check_inertia(model)
    if not duration > 0:
        raise AnalysisError(f"duration must be > 0 s (got {duration})")
    u_of = torque_function(torques, profile)
    q0, qd0 = np.asarray(q0, float), np.asarray(qd0, float)
    if np.min(terms(model, q0).l) <= 0:
        raise AnalysisError("the start pose puts a spring at zero length")

    times, values = torque_table(torques, profile)
    t_eval = np.linspace(0.0, duration, samples)
    # a profile's corners are not smooth: limit the step to its spacing so none is stepped over
    max_step = float(np.min(np.diff(times))) if len(times) > 1 else np.inf
    t, Y, code, t_stop, _, _ = _core.simulate_motion(
        packed(model),
        body(model),
        np.concatenate([q0, qd0, [0.0]]),
        float(duration),
        t_eval,
        float(rtol),
        float(atol),
        max_step,
        MAX_EVALUATIONS,
        collapse_floor(model),
        times,
        values,
    )
    if progress is not None:
        progress(1.0)
    failure = failure_message(code, t_stop, duration)
    if failure is not None:
        raise AnalysisError(failure)
    status = "completed"
    if code == EVENT:
        status = f"stopped at t = {t_stop:.6g} s: a spring collapsed to zero length"
    if len(t) == 0:
        raise AnalysisError("integration stopped before the first sample")
    q, qd, W = Y[:, :3], Y[:, 3:6], Y[:, 6]
    E = total_energy(model, q, qd)
    scale = energy_scale(model, q, qd, E)
    drift = float(np.max(np.abs(E - E[0] - W)) / scale)
    return SimulationResult(
        mechanism=model.name,
        start=Start(q0.tolist(), qd0.tolist()),
        t=t.tolist(),
        q=q.tolist(),
        qdot=qd.tolist(),
        u=np.array([u_of(tk) for tk in t]).tolist(),
        energy=E.tolist(),
        work=W.tolist(),
        energy_drift=drift,
        energy_scale=scale,
        status=status,
        settings=SimulationSettings(
            "DOP853",
            rtol,
            atol,
            duration,
            "profile" if profile is not None else np.asarray(torques, float).tolist(),
            model.damping.tolist(),
        ),
        model=model_summary(model),
    )
