"""Computed-torque control of the spring 3-RPR with 1, 2 or 3 actuators at the base joints,
and the linearised controllability of every stable equilibrium.
Theory: [theory/dynamics.md](../../../docs/theory/dynamics.md#computed-torque-control).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import numpy as np

from mechsyn import _core
from mechsyn.dynamics.equations import com_offset, input_matrix, mass_matrix
from mechsyn.dynamics.simulate import (
    BUDGET,
    EVENT,
    MAX_EVALUATIONS,
    SINGULAR,
    TOO_SMALL_STEP,
    UNDEFINED,
    budget_message,
    check_inertia,
    collapse_floor,
    model_and_tolerances,
    undefined_message,
)
from mechsyn.errors import AnalysisError
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.model.summary import SpringRPRSummary, model_summary
from mechsyn.schema.models import Spec
from mechsyn.statics.energy import energy_gradient_hessian, length_derivatives, terms

OUTPUT_SIZE = {"pose": 3, "com": 2, "origin": 2}


def default_outputs(n_actuators: int) -> str:
    return {1: "theta", 2: "com", 3: "pose"}[n_actuators]


def output(model: SpringRPRModel, kind: str, legs: list[int], q: np.ndarray, qd: np.ndarray):
    """(y, Dh, kappa, angular mask) of an output kind at state (q, q')."""
    if kind == "pose":
        return q.copy(), np.eye(3), np.zeros(3), np.array([False, False, True])
    if kind == "origin":
        return q[:2].copy(), np.eye(3)[:2], np.zeros(2), np.array([False, False])
    if kind == "com":
        sc = com_offset(model, q)
        Dh = np.array([[1.0, 0.0, -sc[1]], [0.0, 1.0, sc[0]]])
        return q[:2] + sc, Dh, -(qd[2] ** 2) * sc, np.array([False, False])
    if kind == "theta":
        t = terms(model, q)
        d, r = t.d[legs], t.r[legs]
        l2 = np.sum(d * d, -1)
        perp_r = np.stack([-r[:, 1], r[:, 0]], -1)
        dd = qd[:2] + qd[2] * perp_r  # d' = B'
        acc0 = -(qd[2] ** 2) * r  # d'' without the q'' part
        cross = lambda a, b: a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
        kappa = cross(d, acc0) / l2 - 2 * cross(d, dd) * np.sum(d * dd, -1) / l2**2
        Dh = input_matrix(model, q)[:, legs].T
        return np.arctan2(d[:, 1], d[:, 0]), Dh, kappa, np.ones(len(legs), bool)
    raise ValueError(f"unknown output {kind!r}")


def _wrap(v: np.ndarray, angular: np.ndarray) -> np.ndarray:
    return np.where(angular, (v + math.pi) % (2 * math.pi) - math.pi, v)


@dataclass(frozen=True)
class FinalError:
    """Where the motion ends against the target: the COM's distance (m), phi's (rad, modulo 2 pi), the
    platform-frame origin's (m)."""

    position: float
    angle: float
    origin: float


@dataclass(frozen=True)
class StateRow:
    """A row of the paper's Table 1: the COM and B_1 (m, world frame), theta_1 (rad, the angle of leg 1 at
    A_1) and phi (rad) of the initial, desired or reached state."""

    state: str
    com: list[float]
    B1: list[float]
    theta1: float
    phi: float


@dataclass(frozen=True)
class Controllability:
    """The linearised controllability of a stable equilibrium with an actuator set: the rank of the
    controllability matrix (of 6), its smallest singular value, the PBH test's margin."""

    equilibrium: int
    actuators: list[str]
    rank: int
    sigma_min: float
    pbh_margin: float
    controllable: bool


@dataclass(frozen=True)
class ControlSettings:
    duration: float  # s, of the reference motion
    settle: float  # s simulated after it
    bandwidth: float  # rad/s, the closed loop's natural frequency
    kp: float
    kd: float
    rtol: float
    atol: float
    method: str


@dataclass(frozen=True)
class ControlResult:
    """`mechsyn control`: the computed-torque motion from `start` to `target` (samples as `SimulationResult`'s),
    the final error, the peak torques, the paper's state table and the controllability of every stable
    equilibrium for every actuator set."""

    mechanism: str
    actuators: list[str]
    outputs: str
    start: list[float]
    target: list[float]
    t: list[float]
    q: list[list[float]]
    qdot: list[list[float]]
    u: list[list[float]]  # (N, 3): torques at A1..A3, 0 where there is no actuator (N m)
    final_error: FinalError
    peak_torques: list[float]  # N m at A1..A3
    table: list[StateRow]
    controllability: list[Controllability]
    status: str
    settings: ControlSettings
    warnings: list[str] = field(default_factory=list)
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians
    model: SpringRPRSummary | None = None  # the resolved mechanism
    start_label: str | None = None  # how the command was given the start and the target (an id or a pose)
    target_label: str | None = None


SQUEEZE_WARNING = 0.1  # warn when a spring is compressed below this fraction of its free length


def squeeze_warnings(model: SpringRPRModel, t: np.ndarray, q: np.ndarray) -> list[str]:
    """Engineering warnings: springs squeezed below SQUEEZE_WARNING of their free length along a motion."""
    ratio = model.lengths(q) / model.free_length  # (N, 3)
    out = []
    for i in range(3):
        k = int(np.argmin(ratio[:, i]))
        if ratio[k, i] < SQUEEZE_WARNING:
            out.append(
                f"spring {i + 1} is squeezed to {ratio[k, i] * model.free_length[i]:.3g} m at t = {t[k]:.4g} s, "
                f"{100 * ratio[k, i]:.2g} % of its free length {model.free_length[i]:.3g} m (a real spring "
                "would be solid or buckle)"
            )
    return out


class _Singular(Exception):
    """The decoupling matrix became singular at time args[0] (s)."""


def computed_torque(
    model: SpringRPRModel,
    kind: str,
    legs: list[int],
    y0: np.ndarray,
    y1: np.ndarray,
    angular: np.ndarray,
    duration: float,
    kp: float,
    kd: float,
):
    """law(t, q, q') -> (u, q''): the computed-torque law (the module's theory page) in the core, u the torques of `legs`
    (N m), q'' = M^-1 (Q - C + H u); _Singular(t) where the decoupling matrix is singular (cond > 1e12)."""
    from mechsyn.dynamics.equations import body
    from mechsyn.statics.energy import packed

    dy = _wrap(np.asarray(y1, float) - y0, angular)
    law = _core.computed_torque_law(
        packed(model),
        body(model),
        kind,
        [int(i) for i in legs],
        [float(v) for v in y0],
        [float(v) for v in dy],
        [bool(a) for a in angular],
        float(duration),
        float(kp),
        float(kd),
    )

    def f(t, q, qd):
        try:
            return law(t, np.ascontiguousarray(q, float), np.ascontiguousarray(qd, float))
        except _core.SingularDecoupling:
            raise _Singular(t) from None

    f.core = law  # type: ignore[attr-defined]  # the law itself, for the core's integrator
    return f


def control(
    model: SpringRPRModel | Spec,
    q_from,
    q_to,
    actuators: list[int],
    duration: float,
    settle: float | None = None,
    outputs: str | None = None,
    bandwidth: float | None = None,
    rtol: float | None = None,
    atol: float | None = None,
    samples: int = 501,
    controllability_table: list[Controllability] | None = None,
    progress=None,
) -> ControlResult:
    """Computed-torque transfer from pose `q_from` to `q_to`, simulated (mechsyn.dynamics.control).

    Parameters
    ----------
    model : SpringRPRModel or Spec
        The mechanism (its loads included: computed torque compensates them), built once
        (`SpringRPRModel.from_spec`); or a spring-3rpr spec, whose model and analysis.simulation tolerances are
        used.
    q_from, q_to : array_like, shape (3,)
        Start and target poses (x, y, phi) of the platform frame (m, m, rad).
    actuators : list of int
        The actuated base joints, 0-based (0 is A1).
    duration : float
        Duration of the quintic reference motion (s).
    settle : float, optional
        Time simulated after `duration` (s; default `duration`).
    outputs : str, optional
        The controlled outputs: "pose" (three actuators), "com" or "origin" (two), "theta" (the actuated
        legs' angles; the default for one).
    bandwidth : float, optional
        Closed-loop natural frequency (rad/s; default 8 / `duration`).
    rtol, atol : float, optional
        Integrator tolerances (default the spec's analysis.simulation, else 1e-10 and 1e-12).
    samples : int
        Output samples over the simulated time.
    controllability_table : list of Controllability, optional
        A controllability table computed before (else it is computed here).
    progress : callable, optional
        Called as ``progress(fraction)`` with the simulated share of the time span.

    Returns
    -------
    ControlResult
        The motion (t in s, poses, velocities), the torques at A1..A3 (N m), the final error and the
        controllability of every stable equilibrium for every actuator set.

    Raises
    ------
    AnalysisError
        Bad actuators, outputs, duration, settle or bandwidth, or a decoupling matrix singular on the way."""
    model, rtol, atol = model_and_tolerances(model, rtol, atol)
    check_inertia(model)
    legs = sorted(set(actuators))
    if not legs or any(a not in (0, 1, 2) for a in legs):
        raise AnalysisError("actuators must be a non-empty subset of A1, A2, A3")
    kind = outputs or default_outputs(len(legs))
    size = len(legs) if kind == "theta" else OUTPUT_SIZE.get(kind)
    if size is None:
        raise AnalysisError(f"unknown outputs {kind!r} (pose, com, origin, theta)")
    if size != len(legs):
        raise AnalysisError(
            f"outputs {kind!r} has {size} components but {len(legs)} actuator(s) are given: "
            "input-output linearisation needs as many outputs as actuators"
        )
    if not duration > 0:
        raise AnalysisError(f"duration must be > 0 s (got {duration})")
    settle = duration if settle is None else settle
    if not settle >= 0:
        raise AnalysisError(f"settle must be >= 0 s (got {settle})")
    omega = bandwidth if bandwidth is not None else 8.0 / duration
    if not omega > 0:
        raise AnalysisError(f"bandwidth must be > 0 rad/s (got {omega})")
    kp, kd = omega**2, 2.0 * omega
    q0, q1 = np.asarray(q_from, float), np.asarray(q_to, float)
    zero = np.zeros(3)
    y0, _, _, angular = output(model, kind, legs, q0, zero)
    y1, _, _, _ = output(model, kind, legs, q1, zero)
    law = computed_torque(model, kind, legs, y0, y1, angular, duration, kp, kd)
    a0 = model.base.mean(axis=0)
    reach = float(np.max(np.linalg.norm(model.base - a0, axis=1)) + np.max(model.free_length)) * 3
    if model.loaded:  # loads hold the platform farther out: three times the region that holds every equilibrium
        from mechsyn.statics.normalize import frame_of

        reach = max(reach, 3 * frame_of(model).ell)
    T = duration + settle
    t_eval = np.linspace(0.0, T, samples)
    t, Y, code, t_stop, event, _ = _core.control_motion(
        law.core,
        np.concatenate([q0, zero]),
        float(T),
        t_eval,
        float(rtol),
        float(atol),
        MAX_EVALUATIONS,
        collapse_floor(model),
        reach,
        float(a0[0]),
        float(a0[1]),
    )
    if progress is not None:
        progress(1.0)
    if code == SINGULAR:
        raise AnalysisError(
            f"the decoupling matrix of outputs {kind!r} became singular at t = {t_stop:.6g} s: "
            "these actuators cannot steer these outputs there"
        )
    if code == UNDEFINED:
        raise AnalysisError(undefined_message(t_stop))
    if code == BUDGET:
        raise AnalysisError(budget_message(t_stop, T))
    status = "completed"
    if code == TOO_SMALL_STEP:
        if len(t) < 2:
            raise AnalysisError("integration failed at the start: the step size fell below the resolution of the time")
        status = (
            f"integration failed after t = {t[-1]:.6g} s (the step size fell below the resolution of the time): "
            "the uncontrolled dynamics ran away; the state reached by then is reported"
        )
    elif code == EVENT:
        which = "a spring collapsed" if event == 0 else "the platform diverged"
        status = f"stopped at t = {t_stop:.6g} s: {which}"
    q, qd = Y[:, :3], Y[:, 3:]
    u = np.zeros((len(t), 3))
    for n, (tn, qn, qdn) in enumerate(zip(t, q, qd)):
        u[n, legs] = law(tn, qn, qdn)[0]
    end = q[-1]
    err = FinalError(
        position=float(np.linalg.norm(model.com_world(end) - model.com_world(q1))),
        angle=float(abs((end[2] - q1[2] + math.pi) % (2 * math.pi) - math.pi)),
        origin=float(np.linalg.norm(end[:2] - q1[:2])),
    )
    return ControlResult(
        mechanism=model.name,
        actuators=[f"A{i + 1}" for i in legs],
        outputs=kind,
        start=q0.tolist(),
        target=q1.tolist(),
        t=t.tolist(),
        q=q.tolist(),
        qdot=qd.tolist(),
        u=u.tolist(),
        final_error=err,
        peak_torques=np.max(np.abs(u), axis=0).tolist(),
        table=summary_table(model, q0, q1, end),
        controllability=controllability_table or [],
        status=status,
        settings=ControlSettings(duration, settle, omega, kp, kd, rtol, atol, "DOP853"),
        warnings=squeeze_warnings(model, t, q),
        model=model_summary(model),
    )


def summary_table(model: SpringRPRModel, q0, q1, q_end) -> list[StateRow]:
    """Rows like the paper's Table 1: initial, desired, reached COM, B_1, theta_1, phi."""

    def row(name: str, q) -> StateRow:
        q = np.asarray(q, float)
        t = terms(model, q)
        B1 = t.d[0] + model.base[0]
        return StateRow(
            name, model.com_world(q).tolist(), B1.tolist(), float(math.atan2(t.d[0, 1], t.d[0, 0])), float(q[2])
        )

    return [row(name, q) for name, q in (("initial", q0), ("desired", q1), ("reached", q_end))]


# --- linearised controllability ---------------------------------------------------------------


def linearisation(model: SpringRPRModel, q: np.ndarray, legs: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """x' = A x + B u about the equilibrium q (x = (dq, dq')): A = [[0, I], [-M^-1 K, -M^-1 Dc]],
    B = [[0], [M^-1 H_S]] with K the Hessian of V and Dc = sum c_i g_i g_i^T the damping matrix."""
    _, _, K = energy_gradient_hessian(model, q)
    _, g, _ = length_derivatives(model, q)  # dl_i/dq (3 springs, 3)
    Dc = np.einsum("i,ij,ik->jk", model.damping, g, g)
    M = mass_matrix(model, q)
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(M, K), -np.linalg.solve(M, Dc)]])
    B = np.vstack([np.zeros((3, len(legs))), np.linalg.solve(M, input_matrix(model, q)[:, legs])])
    return A, B


STATE = ["x", "y", "phi", "x_rate", "y_rate", "phi_rate"]  # m, m, rad, m/s, m/s, rad/s: deviations from q*


@dataclass(frozen=True)
class StateSpaceModel:
    """The linearised plant about one stable equilibrium (its id and pose q*, m, m, rad): x' = A x + B u,
    y = C x + D u (the matrices python-control's ``ss(A, B, C, D)`` takes, as lists of rows)."""

    equilibrium: int
    pose: list[float]
    A: list[list[float]]
    B: list[list[float]]
    C: list[list[float]]
    D: list[list[float]]


@dataclass(frozen=True)
class LinearisedModels:
    """The linearised plants of every stable equilibrium: the state (deviations of q and q' from (q*, 0)), the
    inputs (the actuated base joints' torques, N m), the outputs (the pose deviation) and the models."""

    state: list[str]
    inputs: list[str]
    outputs: list[str]
    models: list[StateSpaceModel]


def linearised_models(model: SpringRPRModel, stable: list[tuple[int, np.ndarray]], legs: list[int]) -> LinearisedModels:
    """The linearised plant about each stable equilibrium (id, pose q*) with the actuators `legs` (0-based):
    x the deviation of (q, q') from (q*, 0) in the order of STATE, u the torques at those base joints (N m), y
    the pose deviation (C = [I 0], D = 0)."""
    out = []
    C = np.hstack([np.eye(3), np.zeros((3, 3))])
    for ident, q in stable:
        A, B = linearisation(model, q, legs)
        out.append(
            StateSpaceModel(
                equilibrium=ident,
                pose=np.asarray(q, float).tolist(),
                A=A.tolist(),
                B=B.tolist(),
                C=C.tolist(),
                D=np.zeros((3, len(legs))).tolist(),
            )
        )
    return LinearisedModels(state=list(STATE), inputs=[f"A{i + 1}" for i in legs], outputs=list(STATE[:3]), models=out)


def krylov_rank(A: np.ndarray, B: np.ndarray, rtol: float = 1e-9) -> int:
    """Dimension of the controllable subspace span{B, AB, A^2 B, ...}, built with an orthonormal
    basis (the controllability staircase): robust where the raw matrix [B, AB, ...] is graded."""
    n = A.shape[0]
    scale = max(np.linalg.norm(A, 2), 1e-300)
    basis = np.zeros((n, 0))
    new = B / np.linalg.norm(B, axis=0)
    while basis.shape[1] < n and new.shape[1]:
        for _ in range(2):  # Gram-Schmidt twice
            new = new - basis @ (basis.T @ new)
        U, sv, _ = np.linalg.svd(new, full_matrices=False)
        keep = sv > rtol * max(1.0, float(np.max(sv)) if sv.size else 1.0)
        if not np.any(keep):
            break
        add = U[:, keep]
        basis = np.hstack([basis, add])
        new = (A / scale) @ add
    return basis.shape[1]


def controllability(
    model: SpringRPRModel, q: np.ndarray, legs: list[int], rtol: float = 1e-9
) -> tuple[int, float, float]:
    """(rank, sigma_min, pbh_margin) of the linearisation about q with actuators `legs`.

    rank: dimension of the controllable subspace (orthonormal Krylov basis); sigma_min: smallest
    singular value of [B, A'B, ..., A'^5 B] with A' = A / |A| and unit columns of B (graded, so
    small even when controllable); pbh_margin: min over the eigenvalues l of A of
    sigma_min([A - l I, B]) / |[A, B]| (the PBH test; 0 means uncontrollable)."""
    A, B = linearisation(model, q, legs)
    As = A / np.linalg.norm(A, 2)
    Bs = B / np.linalg.norm(B, axis=0)
    blocks, P = [], Bs
    for _ in range(6):
        blocks.append(P)
        P = As @ P
    sv = np.linalg.svd(np.hstack(blocks), compute_uv=False)
    norm = np.linalg.norm(np.hstack([A, B]), 2)
    margin = (
        min(
            float(np.linalg.svd(np.hstack([A - lam * np.eye(6), B]), compute_uv=False)[-1])
            for lam in np.linalg.eigvals(A)
        )
        / norm
    )
    return krylov_rank(A, B, rtol), float(sv[5]), float(margin)


def controllability_table(model: SpringRPRModel, stable: list[tuple[int, np.ndarray]]) -> list[Controllability]:
    """Rank and sigma_min for every stable equilibrium (index, pose) and every actuator set."""
    check_inertia(model)
    out = []
    for idx, q in stable:
        for n in (1, 2, 3):
            for legs in itertools.combinations(range(3), n):
                rank, smin, margin = controllability(model, q, list(legs))
                out.append(Controllability(idx, [f"A{i + 1}" for i in legs], rank, smin, margin, rank == 6))
    return out
