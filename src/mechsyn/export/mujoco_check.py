"""A second opinion from MuJoCo, an engine nobody here wrote (the only module that imports mujoco).
Theory: [theory/mujoco.md](../../../docs/theory/mujoco.md#the-mujoco-check).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import importlib.util
import math
from contextlib import contextmanager
from dataclasses import dataclass, fields

import numpy as np

from mechsyn.errors import AnalysisError

if TYPE_CHECKING:
    from mechsyn.export.trajectory import Feedforward

EXTRA = "pip install 'mechsyn[mujoco]'"
SETTLE = 0.2  # s after the motion
PERTURBATION = 1e-3  # frame lengths
TOLERANCE = 1e-6  # frame lengths
LEAVE = 100.0  # a saddle has left when it is this many perturbations away
MAX_TIME = 600.0  # s of simulated time per equilibrium, at most


# The 3-RRR check passes when the balanced design's free base moves at most this fraction of the original's
# (worst of displacement and rotation, at both time steps). The servos follow the plan with feed-forward to
# ~2e-6 rad (the result's tracking_error); what the balanced design then leaves is MuJoCo's integration error,
# which halves with the step (1.5e-5 then 7e-6 on the shipped trajectory design). The limit is ten times that;
# a servo lagging the plan by 8 mrad leaves 2.5e-3 (the trajectory design is reactionless only on its plan).
RATIO_LIMIT = 1e-4
MAX_STEPS = 1_000_000  # MuJoCo steps per check, all runs together: a bound on the work of extreme specs


@dataclass(frozen=True)
class MujocoSettings:
    """How MuJoCo ran: its time step (s), integrator, constraint solref and solimp (None without equality
    constraints), gravity (m/s^2) and version."""

    timestep: float
    integrator: str
    solref: list[float] | None
    solimp: list[float] | None
    gravity: list[float]
    mujoco: str


@dataclass(frozen=True)
class SpringRunSettings(MujocoSettings):
    """The spring platform's runs: the springs' damping (N s/m) and where the runs' damping came from, the start's
    perturbation and the settling tolerance (m), the longest run (s), the distance used and the frame length (m)."""

    spring_damping: list[float]
    damping_source: str
    perturbation: float
    tolerance: float
    max_time: float
    distance: str
    frame_length: float


@dataclass(frozen=True)
class FreeBaseSettings(MujocoSettings):
    """The 3-RRR's free-base runs: their duration (s), what the servos follow and the base's mass (kg)."""

    duration: float
    servo_targets: str
    base_mass: float


@dataclass(frozen=True)
class EquilibriumRun:
    """One damped run from near equilibrium `index`: whether it settled (a stable one) or left (a saddle), its
    final distance from the equilibrium (m) and time (s), and the pose joints' damping (N s/m, N s/m, N m s)."""

    index: int
    stable: bool
    settled: bool
    distance: float
    time: float
    pose_damping: list[float]


@dataclass(frozen=True)
class HalfStepRuns:
    """The same runs at half the time step (s)."""

    equilibria: list[EquilibriumRun]
    timestep: float


@dataclass(frozen=True)
class SpringCheck:
    """`mechsyn check-mujoco` of a spring-3rpr spec: a damped run from near each equilibrium, at the model's time
    step and at half of it, and MuJoCo's warnings."""

    mechanism: str
    equilibria: list[EquilibriumRun]
    settings: SpringRunSettings
    refined: HalfStepRuns
    mujoco_warnings: list[str]

    @property
    def unconfirmed(self) -> list[int]:
        """The equilibria MuJoCo did not confirm: a stable one that did not settle, a saddle that was not left."""
        return [r.index for r in self.equilibria if not r.settled]


@dataclass(frozen=True)
class BaseMotion:
    """How far a free base moved along the motion: displacement (m) and rotation (rad), the largest of each."""

    max_base_displacement: float
    max_base_rotation: float


@dataclass(frozen=True)
class FreeBaseRuns:
    """The original and the balanced design on a free base at one time step (s): their base motions, the worst
    loop-closure violation (m) and servo tracking error (rad) of the two, and the ratios balanced/original."""

    original: BaseMotion
    balanced: BaseMotion
    loop_violation: float
    tracking_error: float
    displacement_ratio: float
    rotation_ratio: float
    timestep: float


@dataclass(frozen=True)
class FreeBaseVerdict:
    """The check: the worst ratio of the two time steps against its limit."""

    ratio: float
    limit: float
    passed: bool
    what: str


@dataclass(frozen=True)
class FreeBaseCheck(FreeBaseRuns):
    """`mechsyn check-mujoco` of a 3rrr spec: the runs at the model's time step (these fields), at half of it
    (`refined`), MuJoCo's warnings and settings, and the verdict."""

    design: str
    mechanism: str
    refined: FreeBaseRuns
    mujoco_warnings: list[str]
    settings: FreeBaseSettings
    check: FreeBaseVerdict


class _Budget:
    """Counts MuJoCo steps against MAX_STEPS (AnalysisError past it)."""

    def __init__(self) -> None:
        self.steps = 0

    def take(self, n: int) -> None:
        self.steps += n
        if self.steps > MAX_STEPS:
            raise AnalysisError(
                f"check-mujoco: more than {MAX_STEPS:,} MuJoCo steps; the model's time scales are "
                "too far apart for its fixed time step (extreme masses, inertias or stiffnesses)"
            )


@contextmanager
def _mujoco_warnings():
    """MuJoCo's warnings collected in a list, instead of appended to MUJOCO_LOG.TXT in the working folder."""
    import mujoco

    seen: list[str] = []
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(seen.append)
    try:
        yield seen
    finally:
        mujoco.set_mju_user_warning(previous)


def _model(xml: str):
    """MjModel of exported XML; AnalysisError with MuJoCo's reason when MuJoCo refuses it."""
    import mujoco

    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        reason = (str(exc).strip().splitlines() or ["no reason given"])[0]
        hint = " (masses or inertias below MuJoCo's minimum?)" if "mass" in reason or "inertia" in reason else ""
        raise AnalysisError(f"MuJoCo refuses the exported model: {reason}{hint}") from None


def _stable(m, d, what: str) -> None:
    """AnalysisError when MuJoCo flagged the run unstable (Nan, Inf or huge accelerations)."""
    import mujoco

    bad = d.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    if bad.number > 0:
        raise AnalysisError(
            f"MuJoCo: the {what} run is unstable (Nan, Inf or huge value in the accelerations, "
            f"{bad.number} times, at t = {d.time:.4g} s with time step {m.opt.timestep:g} s); no check "
            "can be made of this spec at that step"
        )


def require_mujoco() -> None:
    if importlib.util.find_spec("mujoco") is None:
        raise AnalysisError(f"check-mujoco needs MuJoCo, the optional extra: {EXTRA}")


def _settings(m) -> dict[str, Any]:
    """The `MujocoSettings` fields of model `m`, as keyword arguments."""
    import mujoco

    return dict(
        timestep=float(m.opt.timestep),
        integrator=mujoco.mjtIntegrator(m.opt.integrator).name,
        solref=m.eq_solref[0].tolist() if m.neq else None,
        solimp=m.eq_solimp[0].tolist() if m.neq else None,
        gravity=m.opt.gravity.tolist(),
        mujoco=mujoco.__version__,
    )


def _set_qpos(m, d, values: dict[str, float]) -> None:
    import mujoco

    for name, v in values.items():
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        d.qpos[m.jnt_qposadr[j]] = v


# --- 3-RRR -----------------------------------------------------------------------------------------


def _run_rrr(
    model, settings, design: str, xml: str, motion: Feedforward, timestep: float, budget: _Budget
) -> tuple[BaseMotion, float, float]:
    """(base motion, loop violation (m), tracking error (rad)) of one free-base run of the exported `xml`."""
    import mujoco

    from mechsyn.balance.counterrotation import built
    from mechsyn.export.mjcf import start_qpos

    m = _model(xml)
    m.opt.timestep = timestep
    for k in range(m.neq):  # keep the constraints' time constant at two steps
        m.eq_solref[k, 0] = 2 * timestep
    d = mujoco.MjData(m)
    legs, rotors = built(model, settings, design)
    t, theta, rate = motion.t, motion.theta, motion.rate
    torque = motion.torque_original if design == "original" else motion.torque
    _set_qpos(m, d, start_qpos(model, legs, rotors, motion.q[0], True))
    mujoco.mj_forward(m, d)
    base0 = d.qpos[:3].copy()
    connect = [k for k in range(m.neq) if m.eq_type[k] == mujoco.mjtEq.mjEQ_CONNECT]
    # no contacts or limits: the constraint rows are the equalities', the same at every step
    rows = np.flatnonzero(
        np.isin(d.efc_id[: d.nefc], connect) & (d.efc_type[: d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    )
    steps = int(round((t[-1] + SETTLE) / timestep))
    budget.take(steps)
    times = np.arange(steps) * timestep
    targets = np.column_stack([np.interp(times, t, theta[:, i]) for i in range(3)])
    rates = np.column_stack([np.interp(times, t, rate[:, i]) for i in range(3)])
    torques = np.column_stack([np.interp(times, t, torque[:, i]) for i in range(3)])
    servo_q = np.array([m.jnt_qposadr[m.actuator_trnid[a, 0]] for a in range(3)])
    base = np.empty((steps, 4))
    viol = np.zeros(steps)
    track = np.zeros(steps)
    for n in range(steps):
        d.ctrl[:3] = targets[n]
        d.ctrl[3:6] = rates[n]
        d.ctrl[6:9] = torques[n]
        mujoco.mj_step(m, d)
        base[n] = d.qpos[[0, 1, 3, 6]]
        # after the step, d.time = times[n] + dt: compare with the plan there
        track[n] = np.max(np.abs(d.qpos[servo_q] - targets[min(n + 1, steps - 1)]))
        if rows.size:
            viol[n] = np.max(np.abs(d.efc_pos[rows]))
    _stable(m, d, design)
    disp = float(np.max(np.hypot(base[:, 0] - base0[0], base[:, 1] - base0[1])))
    rot = float(np.max(np.abs(2.0 * np.arctan2(base[:, 3], base[:, 2]))))
    return BaseMotion(disp, rot), float(viol.max()), float(track.max())


def check_three_rrr(
    model,
    design: str = "counterrotation",
    base_mass: float | None = None,
    timestep: float | None = None,
    *,
    settings=None,
) -> FreeBaseCheck:
    """Free-base MuJoCo runs of the balanced design and the original over the same motion (the module's theory
    page): `model` a `ThreeRRRModel` with its `settings` (`BalanceSettings`), or a 3rrr spec."""
    require_mujoco()
    from mechsyn.export.mjcf import TIMESTEP_RRR

    if design not in ("counterrotation", "trajectory"):
        raise AnalysisError(
            f"--design {design}: the check compares a balanced design (counterrotation or trajectory) with the original"
        )
    from mechsyn.balance.counterrotation import inputs
    from mechsyn.export.mjcf import three_rrr
    from mechsyn.export.trajectory import feedforward

    model, settings = inputs(model, settings)
    dt = timestep or TIMESTEP_RRR
    motion = feedforward(model, settings, design)  # the design's motion, planned once: both designs follow it
    xml = {
        "original": three_rrr(model, "original", "free", base_mass, settings=settings).xml,
        design: three_rrr(model, design, "free", base_mass, (motion.t, motion.q), settings=settings).xml,
    }
    budget = _Budget()
    with _mujoco_warnings() as seen:
        runs = [
            _runs(
                _run_rrr(model, settings, "original", xml["original"], motion, step, budget),
                _run_rrr(model, settings, design, xml[design], motion, step, budget),
                step,
            )
            for step in (dt, dt / 2)
        ]
    return _finish_rrr(model.name, design, xml[design], float(motion.t[-1]), runs[0], runs[1], seen)


def _runs(orig: tuple[BaseMotion, float, float], bal: tuple[BaseMotion, float, float], step: float) -> FreeBaseRuns:
    (o, o_loop, o_track), (b, b_loop, b_track) = orig, bal
    return FreeBaseRuns(
        original=o,
        balanced=b,
        loop_violation=max(o_loop, b_loop),
        tracking_error=max(o_track, b_track),
        displacement_ratio=b.max_base_displacement / o.max_base_displacement if o.max_base_displacement > 0 else 0.0,
        rotation_ratio=b.max_base_rotation / o.max_base_rotation if o.max_base_rotation > 0 else 0.0,
        timestep=step,
    )


def _finish_rrr(
    name: str, design: str, xml: str, end: float, runs: FreeBaseRuns, refined: FreeBaseRuns, warnings: list[str]
) -> FreeBaseCheck:
    from mechsyn.export.trajectory import SAMPLES

    m = _model(xml)
    settings = FreeBaseSettings(
        **_settings(m),
        duration=end + SETTLE,
        servo_targets="joint angles and rates of the "
        "motion, with mechsyn's inverse-dynamics torques fed forward, "
        f"{SAMPLES} samples, linear interpolation",
        base_mass=float(m.body_mass[1]),
    )
    worst = max(max(r.displacement_ratio, r.rotation_ratio) for r in (runs, refined))
    verdict = FreeBaseVerdict(
        ratio=worst,
        limit=RATIO_LIMIT,
        passed=bool(worst <= RATIO_LIMIT),
        what="free-base motion balanced/original, worst of displacement and rotation at both steps",
    )
    return FreeBaseCheck(
        **{f.name: getattr(runs, f.name) for f in fields(runs)},
        design=design,
        mechanism=name,
        refined=refined,
        mujoco_warnings=warnings,
        settings=settings,
        check=verdict,
    )


# --- spring 3-RPR ----------------------------------------------------------------------------------


def check_spring(spec, timestep: float | None = None) -> SpringCheck:
    """Damped MuJoCo runs from near every equilibrium (the module's theory page)."""
    require_mujoco()
    from mechsyn.export.mjcf import TIMESTEP_RPR, spring_rpr
    from mechsyn.model.spring_rpr import SpringRPRModel
    from mechsyn.statics.equilibria import SearchSettings, equilibria
    from mechsyn.statics.normalize import normalized

    model = SpringRPRModel.from_spec(spec)
    if not model.inertia > 0:
        raise AnalysisError(
            "mechanism.platform.inertia: check-mujoco needs a platform inertia > 0 (with none the "
            "platform's rotation has no dynamics for MuJoCo to integrate)"
        )
    _, frame = normalized(model)
    ell = float(frame.ell)
    from_spec = bool(np.any(model.damping > 0))
    result = equilibria(model, SearchSettings.of(spec))
    dt = timestep or TIMESTEP_RPR
    xml = spring_rpr(spec, damping=list(model.damping)).xml
    plans = []
    for e in result.equilibria:
        q_eq = e.pose.array
        if from_spec:
            D = _spring_damping(model, q_eq, model.damping)
            c, rate = np.zeros(3), _slowest_rate(model, q_eq, D)
        elif e.stable:
            c, rate = _best_damping(model, q_eq)
        else:
            c, rate = _pose_damping(model, math.sqrt(float(np.mean(model.stiffness)) / model.mass)), None
        plans.append((q_eq, c, min(MAX_TIME, 15.0 / rate) if rate and rate > 0 else MAX_TIME))
    budget = _Budget()
    with _mujoco_warnings() as seen:
        runs, half = (_spring_runs(model, result, plans, xml, step, ell, budget) for step in (dt, dt / 2))
    settings = SpringRunSettings(
        **_settings(_model(xml)),
        spring_damping=[float(c) for c in model.damping],
        damping_source="the spec's springs"
        if from_spec
        else "the pose joints, per equilibrium (pose_damping: N s/m, N s/m, N m s), for this check only",
        perturbation=PERTURBATION * ell,
        tolerance=TOLERANCE * ell,
        max_time=MAX_TIME,
        distance="sqrt(dx^2 + dy^2 + (l dphi)^2), m",
        frame_length=ell,
    )
    return SpringCheck(
        mechanism=spec.name,
        equilibria=runs,
        settings=settings,
        refined=HalfStepRuns(half, dt / 2),
        mujoco_warnings=seen,
    )


def _spring_runs(model, result, plans, xml: str, step: float, ell: float, budget: _Budget) -> list[EquilibriumRun]:
    """One damped run from near each equilibrium at time step `step`."""
    import mujoco

    from mechsyn.export.mjcf import spring_legs

    m = _model(xml)
    m.opt.timestep = step
    for k in range(m.neq):
        m.eq_solref[k, 0] = 2 * step
    rows = []
    for i, (e, (q_eq, c, limit)) in enumerate(zip(result.equilibria, plans)):
        m.dof_damping[:3] = c  # the pose joints x, y, phi come first
        direction = _direction(model, q_eq, e.stable, ell)
        start = q_eq + PERTURBATION * ell * direction
        d = mujoco.MjData(m)
        _set_qpos(m, d, spring_legs(model, start))
        mujoco.mj_forward(m, d)
        eps = PERTURBATION * ell
        dist, t_done = _distance(d, q_eq, ell), None
        while d.time < limit:
            budget.take(100)
            mujoco.mj_step(m, d, 100)
            dist = _distance(d, q_eq, ell)
            if e.stable and dist <= TOLERANCE * ell and np.max(np.abs(d.qvel[:3])) <= TOLERANCE * ell:
                t_done = d.time
                break
            if not e.stable and dist >= LEAVE * eps:
                t_done = d.time
                break
        _stable(m, d, f"equilibrium {i}")
        rows.append(
            EquilibriumRun(
                index=i,
                stable=bool(e.stable),
                settled=t_done is not None,
                distance=dist,
                time=float(d.time),
                pose_damping=[float(v) for v in c],
            )
        )
    return rows


def _distance(d, q_eq: np.ndarray, ell: float) -> float:
    dq = d.qpos[:3] - q_eq
    dq[2] = math.remainder(dq[2], 2 * math.pi)
    return float(math.sqrt(dq[0] ** 2 + dq[1] ** 2 + (ell * dq[2]) ** 2))


def _direction(model, q: np.ndarray, stable: bool, ell: float) -> np.ndarray:
    """Unit direction of the start's displacement, in (m/ell, m/ell, rad) scaled back to pose units."""
    from mechsyn.statics.energy import energy_gradient_hessian

    if stable:
        v = np.array([1.0, 1.0, 1.0]) / math.sqrt(3.0)
    else:
        _, _, H = energy_gradient_hessian(model, q)
        S = np.diag([1.0, 1.0, ell])  # normalised coordinates: phi in lengths
        Hn = S @ H @ S
        w, V = np.linalg.eigh(Hn)
        v = V[:, 0]
    return np.array([v[0], v[1], v[2] / ell])


def _spring_damping(model, q: np.ndarray, c: np.ndarray) -> np.ndarray:
    """The pose damping matrix sum_i c_i dl_i/dq dl_i/dq^T (N s/m; N m s for phi) of dampers along the springs."""
    from mechsyn.statics.energy import length_derivatives

    G = length_derivatives(model, q)[1]
    return G.T @ (np.asarray(c, float)[:, None] * G)


def _pose_damping(model, beta: float) -> np.ndarray:
    return beta * np.array([model.mass, model.mass, model.inertia + model.mass * float(model.com @ model.com)])


def _slowest_rate(model, q: np.ndarray, D: np.ndarray) -> float:
    """The slowest decay rate (1/s) of the linearised damped motion about equilibrium q (damping matrix D)."""
    from mechsyn.dynamics.equations import mass_matrix
    from mechsyn.statics.energy import energy_gradient_hessian

    M = mass_matrix(model, q)
    H = energy_gradient_hessian(model, q)[2]
    A = np.block([[np.zeros((3, 3)), np.eye(3)], [-np.linalg.solve(M, H), -np.linalg.solve(M, D)]])
    return float(-np.max(np.linalg.eigvals(A).real))


def _best_damping(model, q: np.ndarray) -> tuple[np.ndarray, float]:
    """The pose-joint damping that makes the slowest mode decay fastest, and that rate (1/s)."""
    ref = math.sqrt(float(np.mean(model.stiffness)) / model.mass)
    grid = ref * np.logspace(-5, 1, 61)
    rates = [_slowest_rate(model, q, np.diag(_pose_damping(model, b))) for b in grid]
    k = int(np.argmax(rates))
    return _pose_damping(model, grid[k]), rates[k]
