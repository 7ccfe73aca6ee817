"""One-actuator switching of the spring 3-RPR: which stable state a constant base torque snaps the platform
into, and where it rests once the torque is released.
Theory: [theory/branches.md](../../../docs/theory/branches.md#switching-with-one-actuator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from mechsyn.errors import AnalysisError
from mechsyn.model.geometry import Pose, frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.dynamics.simulate import DEFAULT_ATOL, DEFAULT_RTOL
from mechsyn.schema.models import Spec
from mechsyn.statics.equilibria import SearchSettings
from mechsyn.statics.energy import equilibrium_near
from mechsyn.statics.normalize import from_normal, normalized, to_normal

JUMP = 1.01  # the held torque, as a multiple of the fold torque
REST = 1e-3  # frame lengths per second: nearly at rest (then Newton must confirm a stable equilibrium)
TURNS = 2  # turns of the actuated leg beyond which a platform under a held torque "turns"
MAX_TIME = 400.0  # s of simulated motion per phase
CHUNK = 5.0  # s per simulation chunk
SAMPLES = 101  # samples per chunk (the kinetic energy's first minimum is read from them)


@dataclass(frozen=True)
class Landing:
    """Where the platform rests under the held torque (N m): its pose and, when it lies on one, the stable state
    whose branch it is on."""

    pose: Pose
    torque: float
    branch_of: int | None


@dataclass(frozen=True)
class SwitchRow:
    """One stable state pushed one way by one actuator: its fold torque (N m) and event, the torque held, what
    the platform did under it (`outcome`: rests, turns, or why not), and the state it rests in after the
    release (an id of `equilibria`; None when it came to rest at none)."""

    actuator: str
    from_: int = field(metadata={"json": "from"})
    sign: str = "+"
    fold_torque: float | None = None
    event: str | None = None
    held_torque: float | None = None
    outcome: str = "no fold in the torque range"
    hold_time: float | None = None  # s under the held torque
    lands_in: Landing | None = None
    after_release: int | None = None
    rest_pose: Pose | None = None


@dataclass(frozen=True)
class StableState:
    index: int  # as in `equilibria`
    pose: Pose
    energy: float  # J
    platform_points: list[list[float]]  # m, world frame


@dataclass(frozen=True)
class Damping:
    values: list[float]  # N s/m per spring
    source: str


@dataclass(frozen=True)
class Protocol:
    """How each row is made: hold `jump` x the fold torque until rest (below `rest_speed` frame lengths per
    second) or `turns` turns, at most `max_time` s a phase, then release."""

    jump: float
    rest_speed: float
    turns: int
    max_time: float
    barrier_energy: float  # J
    simulated_time: float  # s, all rows together
    summary: str
    base: list[list[float]]  # the base anchors (m)


@dataclass(frozen=True)
class Edge:
    """One actuator takes stable state `from_` to `to` (from != to)."""

    actuator: str
    from_: int = field(metadata={"json": "from"})
    to: int = 0


@dataclass(frozen=True)
class SwitchingSetup:
    stable_states: list[StableState]
    damping: Damping
    protocol: Protocol


@dataclass(frozen=True)
class SwitchingResult:
    """The switching table of one or more actuators (the module's theory page). Poses (m, m, rad); torques N m."""

    mechanism: str
    stable_states: list[StableState]  # at zero torque
    damping: Damping
    protocol: Protocol
    rows: list[SwitchRow]
    graph: list[Edge] = field(default_factory=list)


def damped(model: SpringRPRModel) -> tuple[SpringRPRModel, list[float], str]:
    """(the model with its spring damping, or sqrt(k m) on every spring when it has none; the damping used
    (N s/m); where it came from)."""
    if np.any(np.asarray(model.damping) > 0):
        return model, [float(c) for c in model.damping], "the spec's springs.damping"
    values = np.sqrt(np.asarray(model.stiffness, float) * model.mass)
    return (
        replace(model, damping=frozen(values)),
        [float(c) for c in values],
        "sqrt(k_i m) on every spring, for this check only (the spec has no damping)",
    )


@dataclass(frozen=True)
class SwitchSettings:
    """How the switching table and `switch` read a mechanism: its equilibria's search (`search`) and the
    integrator's tolerances (`rtol`, `atol`) of the motions they simulate."""

    search: SearchSettings = field(default_factory=SearchSettings)
    rtol: float = DEFAULT_RTOL
    atol: float = DEFAULT_ATOL

    @classmethod
    def of(cls, spec: Spec) -> SwitchSettings:
        """The settings of a spec: its analysis.equilibria and analysis.simulation (else the defaults)."""
        from mechsyn.dynamics.simulate import tolerances

        return cls(SearchSettings.of(spec), *tolerances(spec, None, None))


def spring_model(
    spec: Spec | SpringRPRModel, settings: SwitchSettings | None, what: str
) -> tuple[SpringRPRModel, SwitchSettings]:
    """(model, settings): a model with its settings (default ones), or a spring-3rpr spec's, read at the edge."""
    if isinstance(spec, SpringRPRModel):
        return spec, settings or SwitchSettings()
    from mechsyn.errors import require_mechanism
    from mechsyn.schema.models import SpringRPR

    require_mechanism(spec, SpringRPR, what)
    return SpringRPRModel.from_spec(spec), settings or SwitchSettings.of(spec)


def _leg_angles(model: SpringRPRModel, q: np.ndarray, leg: int) -> np.ndarray:
    """Unwrapped absolute angle of leg `leg` along poses q (n, 3)."""
    from mechsyn.statics.energy import terms

    d = terms(model, q).d[:, leg]
    return np.unwrap(np.arctan2(d[:, 1], d[:, 0]))


def _newton(par, model: SpringRPRModel, q: np.ndarray, tau: float) -> np.ndarray | None:
    """The equilibrium under the torque tau (N m) at the parameter's joint near q (Newton in the core); None when
    it does not converge."""
    return equilibrium_near(
        model,
        q,
        torque_leg=par.index[0],
        torque=tau,
        maxit=40,
        step_rel=1e-14,
        g_tol=1e-9 * float(np.max(model.stiffness)),
    )


def _dist(a: np.ndarray, b: np.ndarray, ell: float) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1]) + ell * abs(math.remainder(a[2] - b[2], 2 * math.pi))


class _Runner:
    """The damped motions of one model (the module's theory page); `damped` is the model with the damping they
    run with, `settings` give their tolerances."""

    def __init__(
        self,
        damped: SpringRPRModel,
        settings: SwitchSettings,
        model: SpringRPRModel,
        par_of,
        ell: float,
        barrier: float,
        stable: list[tuple[int, np.ndarray]],
    ):
        self.damped, self.settings, self.model, self.par_of, self.ell = damped, settings, model, par_of, ell
        self.normal = normalized(model)  # (model, frame) of the released platform's gradient flow
        self.barrier = barrier  # J: the lowest saddle energy of V at zero torque
        self.stable = stable
        self.simulated = 0.0  # s of motion integrated, for the report

    def _chunk(self, q, v, torques):
        from mechsyn.dynamics.simulate import simulate

        st = self.settings
        r = simulate(self.damped, q, v, CHUNK, torques=torques, rtol=st.rtol, atol=st.atol, samples=SAMPLES)
        self.simulated += float(r.t[-1])
        if r.status != "completed":
            raise AnalysisError(f"the switching simulation stopped: {r.status}")
        return np.array(r.t), np.array(r.q), np.array(r.qdot)

    def _kinetic(self, q, v):
        from mechsyn.dynamics.equations import kinetic_energy

        return kinetic_energy(self.model, q, v)

    def hold(self, q0: np.ndarray, leg: int, tau: float) -> tuple[str, np.ndarray, float]:
        """Motion from q0 at rest under the torque tau at A_leg: ("rests", equilibrium of V - tau theta, t)
        or ("turns", pose at the end of the first swing, t of that swing)."""
        par = self.par_of(leg)
        torques = [0.0, 0.0, 0.0]
        torques[leg] = tau
        q, v, t = np.asarray(q0, float), np.zeros(3), 0.0
        th0 = th_start = float(_leg_angles(self.model, q[None], leg)[0])
        qs: list[np.ndarray] = []  # the samples, kept until the first swing is known
        ks: list[np.ndarray] = []
        ts: list[np.ndarray] = []
        swing = None
        while t < MAX_TIME:
            tt, Q, Qd = self._chunk(q, v, torques)
            if swing is None:
                qs.append(Q)
                ks.append(self._kinetic(Q, Qd))
                ts.append(t + tt)
            th = _leg_angles(self.model, Q, leg)
            th += th0 - th[0]
            q, v, t, th0 = Q[-1], Qd[-1], t + tt[-1], float(th[-1])
            if abs(th[-1] - th_start) > 2 * math.pi * TURNS:
                if swing is None:
                    swing = _first_swing(np.concatenate(ts), np.concatenate(qs), np.concatenate(ks))
                return "turns", swing[1], swing[0]
            if math.hypot(v[0], v[1]) + self.ell * abs(v[2]) < REST * self.ell:
                qe = _newton(par, self.model, q, tau)
                if (
                    qe is not None
                    and np.linalg.eigvalsh(par.fgh(self.model, qe, tau)[2])[0] > 0
                    and _dist(qe, q, self.ell) < 1e-2 * self.ell
                ):
                    return "rests", qe, t
        raise AnalysisError(
            f"under the held torque {tau:.6g} N m at A{leg + 1} the platform neither came to rest "
            f"nor turned within {MAX_TIME:g} s"
        )

    def release(self, q0: np.ndarray) -> tuple[int | None, np.ndarray, float]:
        """The free damped motion from q0 at rest: (index of the stable state it rests in, or None; its
        pose; the time after which it was known)."""
        from mechsyn.dynamics.equations import total_energy

        q, v, t = np.asarray(q0, float), np.zeros(3), 0.0
        while True:
            if float(total_energy(self.model, q[None], v[None])[0]) < self.barrier:
                end = self._flow(q)
                if end is not None:
                    return self._which(end), end, t
            if t >= MAX_TIME:
                raise AnalysisError(f"after the release the platform did not come to rest within {MAX_TIME:g} s")
            tt, Q, Qd = self._chunk(q, v, (0.0, 0.0, 0.0))
            E = total_energy(self.model, Q, Qd)
            below = np.flatnonzero(E < self.barrier)
            if below.size:  # continue from the first sample below every saddle
                k = int(below[0])
                q, v, t = Q[k], Qd[k], t + float(tt[k])
                if k == 0:  # the start was below already and its flow failed: go on to the chunk's end
                    q, v, t = Q[-1], Qd[-1], t + float(tt[-1])
            else:
                q, v, t = Q[-1], Qd[-1], t + float(tt[-1])
            if math.hypot(v[0], v[1]) + self.ell * abs(v[2]) < REST * self.ell:
                qe = _newton(self.par_of(0), self.model, q, 0.0)
                if qe is not None and _dist(qe, q, self.ell) < 1e-2 * self.ell and self._which(qe) is not None:
                    return self._which(qe), qe, t

    def _flow(self, q0: np.ndarray) -> np.ndarray | None:
        """The end of the gradient flow q' = -W grad V (W = diag(1, 1, 1/ell^2) / k_ref: the normalised model's
        flow) from q0, until the normalised gradient is below 1e-6, polished by Newton; None unless it is one
        of the stable states."""
        from mechsyn.statics.barriers import flow

        mn, fr = self.normal
        path, _ = flow(mn, to_normal(fr, np.asarray(q0, float)[None])[0], 1e-8, 1e-10, 1e-6)
        qe = _newton(self.par_of(0), self.model, from_normal(fr, path[-1:])[0], 0.0)
        if qe is None or self._which(qe) is None:
            return None
        return qe

    def _which(self, q: np.ndarray) -> int | None:
        best = min(self.stable, key=lambda s: _dist(s[1], q, self.ell))
        return best[0] if _dist(best[1], q, self.ell) < 1e-6 * self.ell else None


def _first_swing(t: np.ndarray, q: np.ndarray, T: np.ndarray) -> tuple[float, np.ndarray]:
    """(time, pose) of the first local minimum of the kinetic energy T after it first exceeds half its
    largest value so far (the end of the jump's first swing); the last sample when there is none."""
    peak = np.flatnonzero(T > 0.5 * np.max(T))
    start = int(peak[0]) if peak.size else 0
    for k in range(max(start, 1), len(T) - 1):
        if T[k] <= T[k - 1] and T[k] < T[k + 1]:
            return float(t[k]), q[k]
    return float(t[-1]), q[-1]


def _fold(tracer, q_s: np.ndarray, sign: float):
    """The first point where the branch of the stable state q_s at zero torque stops being stable in the
    direction `sign` of the torque: (kind "LP" | "BP", torque, pose), or None inside the range."""
    br = tracer.trace(np.append(q_s, 0.0), sign)
    for a, c in zip(br.points[:-1], br.points[1:]):
        if np.any(c.eig < 0):
            if a.tangent[3] * c.tangent[3] < 0:
                y, _ = tracer.locate_fold(a, c)
                return "LP", float(y[3]), y[:3]
            return "BP", float(c.p), c.q
    return None


def _branch_at_zero(tracer, runner: "_Runner", q: np.ndarray, tau: float) -> int | None:
    """The stable state at zero torque that the branch through the equilibrium (q, tau) reaches when the torque
    is lowered quasi-statically, staying stable all the way; None when it folds or leaves the range first."""
    br = tracer.trace(np.append(q, tau), -math.copysign(1.0, tau))
    for a, c in zip(br.points[:-1], br.points[1:]):
        if np.any(c.eig < 0):
            return None
        if a.p * c.p <= 0:
            w = a.p / (a.p - c.p) if a.p != c.p else 0.0
            qe = _newton(runner.par_of(0), runner.model, a.q + w * (c.q - a.q), 0.0)
            return None if qe is None else runner._which(qe)
    return None


def _barrier(model: SpringRPRModel) -> float:
    """The lowest energy (J) of a saddle of V: a critical point of index >= 1 of the complete set, or a pose
    with a collapsed spring (the module's theory page)."""
    from mechsyn.statics.energy import energy
    from mechsyn.statics.equilibria import classify, complete_set
    from mechsyn.statics.normalize import normalized, spec_energy

    mn, fr = normalized(model)
    roots, _, singular, _ = complete_set(mn)
    _, index, _, _ = classify(mn, roots)
    values = list(energy(mn, roots[index >= 1])) if len(roots) else []
    values += [float(energy(mn, np.array([c.pose.x, c.pose.y, c.pose.phi]))) for c in singular]
    return float(spec_energy(fr, mn, np.array(min(values)))) if values else math.inf


def switching(
    model: SpringRPRModel | Spec,
    actuators: list[str] | None = None,
    value_range: tuple[float, float] | None = None,
    progress=None,
    states: list[int] | None = None,
    settings: SwitchSettings | None = None,
) -> SwitchingResult:
    """The switching table of the spring-3rpr model (or spec: its model and settings are read from it) for
    `actuators` (default A1, A2, A3) over the torque range (default that of
    `mechsyn.statics.branches.default_range`); see the module's theory page. `progress(fraction)` is called
    after each row; `states`: rows only for these stable states; `settings`: the search and the tolerances."""
    from mechsyn.statics.branches import Tracer, default_range, parameter_of
    from mechsyn.statics.equilibria import equilibria
    from mechsyn.statics.normalize import frame_of

    model, settings = spring_model(model, settings, "switching")
    actuators = actuators or ["A1", "A2", "A3"]
    pars = {a: parameter_of(None, model, a, None) for a in actuators}
    ell = frame_of(model).ell
    nominal = equilibria(model, settings.search)
    stable = [(k, e.pose.array) for k, e in enumerate(nominal.equilibria) if e.stable]
    rows_of = [(k, q) for k, q in stable if states is None or k in states]  # the rows' starting states
    moving, damping, source = damped(model)
    runner = _Runner(
        moving,
        settings,
        model,
        lambda leg: pars.get(f"A{leg + 1}") or parameter_of(None, model, f"A{leg + 1}", None),
        ell,
        _barrier(model),
        stable,
    )
    rows: list[SwitchRow] = []
    total = len(actuators) * len(rows_of) * 2
    for a in actuators:
        par = pars[a]
        leg = par.index[0]
        lo, hi = value_range if value_range is not None else default_range(par, model)
        tracer = Tracer(model, par, lo, hi)
        for k, q_s in rows_of:
            for sign in (+1.0, -1.0):
                row = SwitchRow(a, k, "+" if sign > 0 else "-")
                found = _fold(tracer, q_s, sign)
                if found is not None:
                    kind, tau_f, q_f = found
                    held = JUMP * tau_f
                    outcome, q_l, t_hold = runner.hold(q_f, leg, held)
                    after, q_r, _ = runner.release(q_l)
                    lands = None
                    if outcome == "rests":
                        lands = Landing(_pose(q_l), held, _branch_at_zero(tracer, runner, q_l, held))
                    row = replace(
                        row,
                        fold_torque=tau_f,
                        event=kind,
                        held_torque=held,
                        outcome=outcome,
                        hold_time=float(t_hold),
                        lands_in=lands,
                        after_release=after,
                        rest_pose=_pose(q_r),
                    )
                rows.append(row)
                if progress is not None:
                    progress(len(rows) / total)
    graph = sorted(
        {
            (r.actuator, r.from_, r.after_release)
            for r in rows
            if r.after_release is not None and r.after_release != r.from_
        }
    )
    state_docs = [
        StableState(k, _pose(q), nominal.equilibria[k].energy, nominal.equilibria[k].platform_points) for k, q in stable
    ]
    protocol = Protocol(
        JUMP,
        REST,
        TURNS,
        MAX_TIME,
        runner.barrier,
        runner.simulated,
        "hold JUMP x the fold torque from the fold pose at rest until the platform rests (or turns: "
        "then release at the end of the first swing); release to zero torque; rest",
        model.base.tolist(),
    )
    return SwitchingResult(
        model.name, state_docs, Damping(damping, source), protocol, rows, [Edge(a, f, t) for a, f, t in graph]
    )


def _pose(q: np.ndarray) -> Pose:
    return Pose(float(q[0]), float(q[1]), float(math.remainder(q[2], 2 * math.pi)))


def attach(result, table: SwitchingResult):
    """The branches result with the switching table's rows, graph and setup."""
    from dataclasses import replace

    return replace(
        result,
        switching=table.rows,
        switching_graph=table.graph,
        switching_setup=SwitchingSetup(table.stable_states, table.damping, table.protocol),
    )
