"""Dynamic one-actuator transfer of the spring 3-RPR between stable equilibria, by optimal control.
Theory: [theory/branches.md](../../../docs/theory/branches.md#dynamic-transfer-by-optimal-control).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from mechsyn import _core
from mechsyn.dynamics.equations import body, mass_matrix
from mechsyn.errors import AnalysisError
from mechsyn.dynamics.switching import SwitchRow, SwitchSettings
from mechsyn.model.geometry import Pose
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.model.summary import SpringRPRSummary, model_summary
from mechsyn.schema.models import Spec
from mechsyn.statics.energy import packed

SEGMENTS = 24
SEEDS = 3  # start guesses tried per duration
STEP = 0.1  # omega_max dt of the RK4 steps
TOL = 1e-8  # scaled defects below this: feasible
SETTLE = 2.0  # free settling time after the profile, in periods of the slowest mode at J


@dataclass(frozen=True)
class TransferError:
    """The simulated distance to J (m) and its angle (rad) at the end of the profile, and the largest in the free
    motion after it."""

    position: float
    angle: float
    position_after: float
    angle_after: float


@dataclass(frozen=True)
class TransferBounds:
    max_torque: float  # N m
    max_torque_source: str
    duration: float  # s
    segments: int


@dataclass(frozen=True)
class TransferVerification:
    """The profile simulated as `simulate --torque-profile` does, then free for `settle_time` s."""

    status: str
    settle_time: float  # s
    t: list[float]
    q: list[list[float]]
    energy_drift: float
    reached: bool


@dataclass(frozen=True)
class Route:
    peak_torque: float  # N m
    time: float  # s
    time_note: str | None = None


@dataclass(frozen=True)
class RouteComparison:
    dynamic: Route  # this profile
    quasi_static: Route | None  # hold past the fold, then release; None when no single push leads to J


@dataclass(frozen=True)
class QuasiStatic:
    rows: list[SwitchRow]  # the switching table's rows of I under this actuator (`mechsyn.dynamics.switching`)
    route_to_target: bool
    comparison: RouteComparison


@dataclass(frozen=True)
class TransferResult:
    """`mechsyn switch`: the least-effort torque profile at one base joint from rest at I to rest at J, its
    simulation, and the quasi-static route it is compared with."""

    mechanism: str
    actuator: str
    start: int = field(metadata={"json": "from"})  # the stable equilibria, indices of `equilibria`
    to: int
    start_pose: Pose  # of I and of J
    target_pose: Pose
    t: list[float]  # s, the knots of the profile
    torque: list[float]  # N m at the actuator, at the knots
    q: list[list[float]]  # poses at the knots (the optimiser's), (S + 1, 3)
    final_error: TransferError
    peak_torque: float  # N m
    effort: float  # integral of u^2 (N^2 m^2 s)
    status: str  # "reached" or "not found"
    bounds: TransferBounds
    verification: TransferVerification
    quasi_static: QuasiStatic  # the switching table's rows of I under this actuator, its route compared
    attempts: list[dict] = field(default_factory=list)
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians
    model: SpringRPRSummary | None = None  # the resolved mechanism


class _Shooting:
    """The multiple-shooting problem of one duration (the module's theory page)."""

    def __init__(
        self,
        model: SpringRPRModel,
        leg: int,
        qI: np.ndarray,
        qJ: np.ndarray,
        T: float,
        U: float,
        w_max: float,
        ell: float,
        w_ref: float,
    ):
        self.model, self.leg, self.T, self.U = model, leg, T, U
        self.S = SEGMENTS
        self.h = T / self.S
        self.sub = max(1, int(math.ceil(self.h * w_max / STEP)))  # RK4 steps per segment
        self.x0 = np.concatenate([qI, np.zeros(3)])
        self.xT = np.concatenate([qJ, np.zeros(3)])
        self.scale = np.array([ell, ell, 1.0, ell * w_ref, ell * w_ref, w_ref])  # state scale
        self.n = self.S - 1
        self.packed, self.body = packed(model), body(model)

    # unknowns z = (inner states scaled (n, 6) flat, inner torques / U (n,))
    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        X = np.vstack([self.x0, z[: 6 * self.n].reshape(self.n, 6) * self.scale, self.xT])
        u = np.concatenate([[0.0], z[6 * self.n :] * self.U, [0.0]])
        return X, u

    def flow(self, X: np.ndarray, ua: np.ndarray, ub: np.ndarray) -> np.ndarray:
        """Integrate states X (B, 6) over one segment under the torque ramp ua -> ub (B,) (RK4 in the core)."""
        c = np.ascontiguousarray
        return _core.rk4_segments(
            self.packed, self.body, c(X, float), c(ua, float), c(ub, float), self.leg, self.h, self.sub
        )

    def defects(self, z: np.ndarray) -> np.ndarray:
        return self.defects_many(z[None])[0]

    def jacobian(self, z: np.ndarray) -> np.ndarray:
        """d defects / dz by central differences, every segment's perturbations in one batch."""
        X, u = self.unpack(z)
        S, n, eps = self.S, self.n, 1e-6
        starts, ua, ub = [], [], []
        for c in range(8):  # 6 start states, the torque at its start, at its end
            for sgn in (1.0, -1.0):
                Xp, up_a, up_b = X[:-1].copy(), u[:-1].copy(), u[1:].copy()
                if c < 6:
                    Xp[:, c] += sgn * eps * self.scale[c]
                elif c == 6:
                    up_a += sgn * eps * self.U
                else:
                    up_b += sgn * eps * self.U
                starts.append(Xp)
                ua.append(up_a)
                ub.append(up_b)
        with np.errstate(all="ignore"):
            end = self.flow(np.vstack(starts), np.concatenate(ua), np.concatenate(ub)).reshape(16, S, 6)
        D = (end[0::2] - end[1::2]) / (2 * eps) / self.scale  # (8, S, 6): d end_s / d (start_s, u_s, u_s+1)
        J = np.zeros((S * 6, 7 * n))
        for s in range(S):
            rows = slice(6 * s, 6 * s + 6)
            if s >= 1:  # start state s is unknown s - 1
                J[rows, 6 * (s - 1) : 6 * s] = D[:6, s].T
                J[rows, 6 * n + s - 1] = D[6, s]
            if s <= n - 1:  # end state s + 1 is unknown s
                J[rows, 6 * s : 6 * s + 6] -= np.eye(6)
                J[rows, 6 * n + s] = D[7, s]
        return np.where(np.isfinite(J), J, 0.0)

    def effort(self, z: np.ndarray) -> float:
        """Integral of u^2 over the piecewise-linear profile, / (U^2 T)."""
        w = np.concatenate([[0.0], z[6 * self.n :], [0.0]])
        return float(np.sum(w[:-1] ** 2 + w[:-1] * w[1:] + w[1:] ** 2) / (3 * self.S))

    def defects_many(self, Z: np.ndarray) -> np.ndarray:
        """`defects` of several unknown vectors (k, n_z) in one batched integration, (k, 6 S)."""
        parts = [self.unpack(z) for z in Z]
        X = np.vstack([x[:-1] for x, _ in parts])
        ua = np.concatenate([u[:-1] for _, u in parts])
        ub = np.concatenate([u[1:] for _, u in parts])
        with np.errstate(all="ignore"):
            end = self.flow(X, ua, ub).reshape(len(Z), self.S, 6)
        d = ((end - np.stack([x[1:] for x, _ in parts])) / self.scale).reshape(len(Z), -1)
        return np.where(np.isfinite(d), d, 1e6)

    def newton(self, z: np.ndarray, iterations: int = 30, chord: bool = False) -> tuple[np.ndarray, float]:
        """Minimum-norm Newton steps on the defects (torques kept within the bound), four step lengths tried
        in one batch; `chord`: the Jacobian of the first iterate is kept. (z, largest defect)."""
        d = self.defects(z)
        miss = float(np.max(np.abs(d)))
        J = None
        for _ in range(iterations):
            if miss < TOL:
                break
            if J is None or not chord:
                J = self.jacobian(z)
            step = _lstsq(J, -d)
            trials = np.array([z + damp * step for damp in (1.0, 0.5, 0.25, 0.125)])
            trials[:, 6 * self.n :] = np.clip(trials[:, 6 * self.n :], -1.0, 1.0)
            D = self.defects_many(trials)
            misses = np.max(np.abs(D), axis=1)
            k = int(np.argmax(misses < miss)) if np.any(misses < miss) else -1
            if k < 0:
                break
            z, d, miss = trials[k], D[k], float(misses[k])
        return z, miss

    def minimise(self, z: np.ndarray, iterations: int = 20) -> tuple[np.ndarray, float, int]:
        """Lower the effort from a feasible z while staying feasible: each step solves the equality-constrained
        QP min effort(z + dz) + rho/2 |dz|^2 subject to J dz = 0 (KKT system; J the defects' Jacobian), then
        Newton projects back onto the defects = 0 manifold; a step is kept only if it is feasible and lowers
        the effort (halved otherwise). Hand-written because SLSQP loses feasibility on this problem (its
        merit function trades the 6 S defects against the effort). (z, largest defect, steps kept)."""
        n_z = len(z)
        G = np.zeros((n_z, n_z))
        k = np.arange(self.n)
        iu = 6 * self.n + k
        G[iu, iu] = 4.0 / (3 * self.S)
        G[iu[:-1], iu[1:]] = G[iu[1:], iu[:-1]] = 1.0 / (3 * self.S)
        rho = 1e-3 / self.S
        kept, miss = 0, float(np.max(np.abs(self.defects(z))))
        e0 = self.effort(z)
        for _ in range(iterations):
            J = self.jacobian(z)
            m = J.shape[0]
            K = np.block([[G + rho * np.eye(n_z), J.T], [J, np.zeros((m, m))]])
            rhs = np.concatenate([-G @ z, np.zeros(m)])
            try:
                dz = _lstsq(K, rhs)[:n_z]
            except (np.linalg.LinAlgError, ValueError):
                break
            step, better = 1.0, False
            while step > 1e-3:
                trial = z + step * dz
                trial[iu] = np.clip(trial[iu], -1.0, 1.0)
                trial, m_trial = self.newton(trial, 8, chord=True)
                if m_trial < TOL and self.effort(trial) < self.effort(z) * (1 - 1e-6):
                    better = True
                    break
                step /= 2
            if not better:
                break
            gain = self.effort(z) - self.effort(trial)
            z, miss, kept = trial, m_trial, kept + 1
            if gain < 1e-4 * e0:
                break
        return z, miss, kept


def _lstsq(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The minimum-norm least-squares solution of A x = b by a complete orthogonal factorisation (LAPACK gelsy:
    QR with column pivoting, several times faster than the SVD of numpy's lstsq on these dense 150-300 row
    systems, and as exact for the rank it decides at rcond 1e-12)."""
    from scipy.linalg import lstsq

    return lstsq(A, b, cond=1e-12, lapack_driver="gelsy", check_finite=False)[0]


def _search(
    sh: "_Shooting", w_max: float, rng: np.random.Generator, rounds: int = 4, batch: int = 400, elite: int = 20
) -> list[np.ndarray]:
    """Starting unknowns (best first) from the random torque profiles whose motions from I end nearest rest
    at J: a cross-entropy search, every profile of a round simulated together as one batch with coarse RK4
    steps (omega_max dt = 0.25); the states at the segment boundaries of those motions are the start nodes."""
    coarse = copy.copy(sh)
    coarse.sub = max(1, int(math.ceil(sh.h * w_max / 0.25)))
    mean, sd = np.zeros(sh.n), np.ones(sh.n)
    pool: list[tuple[float, np.ndarray]] = []
    for _ in range(rounds):
        w = np.clip(mean + sd * rng.standard_normal((batch, sh.n)), -1.0, 1.0)
        u = np.hstack([np.zeros((batch, 1)), w * sh.U, np.zeros((batch, 1))])
        X = np.tile(sh.x0, (batch, 1))
        path = []
        with np.errstate(all="ignore"):
            for k in range(sh.S):
                X = coarse.flow(X, u[:, k], u[:, k + 1])
                path.append(X)
            cost = np.linalg.norm((X - sh.xT) / sh.scale, axis=1)
        cost = np.where(np.isfinite(cost), cost, np.inf)
        order = np.argsort(cost, kind="stable")[:elite]
        inner = np.stack(path[:-1], 1)  # (batch, S - 1, 6)
        pool += [(float(cost[i]), np.concatenate([(inner[i] / sh.scale).ravel(), w[i]])) for i in order]
        mean, sd = w[order].mean(0), np.maximum(w[order].std(0), 0.05)
    pool.sort(key=lambda c: c[0])
    return [z for _, z in pool]


def natural_frequencies(model: SpringRPRModel, q: np.ndarray) -> np.ndarray:
    """Undamped natural frequencies (rad/s) at a stable equilibrium q: sqrt of the eigenvalues of M^-1 H."""
    from mechsyn.statics.energy import hessian

    w2 = np.linalg.eigvals(np.linalg.solve(mass_matrix(model, q), hessian(model, q))).real
    return np.sqrt(np.maximum(np.sort(w2), 0.0))


def _rest_pose(eq) -> np.ndarray:
    return np.array([eq.pose.x, eq.pose.y, eq.pose.phi])


def transfer(
    model: SpringRPRModel | Spec,
    start: int,
    target: int,
    actuator: str,
    max_torque: float | None = None,
    duration: float | None = None,
    seed: int = 0,
    progress=None,
    settings: SwitchSettings | None = None,
) -> TransferResult:
    """A rest-to-rest torque profile at `actuator` from stable equilibrium `start` to `target` (indices of
    `mechsyn.statics.equilibria`), within |u| <= max_torque (default: the smallest fold torque that removes
    `start` quasi-statically under this actuator, i.e. what the quasi-static route needs) over `duration` s
    (default: three periods of the slowest mode at `start`). Of the spring-3rpr model (or spec: its model and
    settings are read from it); `settings`: the equilibria's search and the tolerances of the verifying
    simulation. Module docstring for the method."""
    from mechsyn.dynamics.switching import spring_model
    from mechsyn.statics.branches import parameter_of
    from mechsyn.statics.equilibria import equilibria
    from mechsyn.statics.normalize import frame_of

    model, settings = spring_model(model, settings, "switch")
    par = parameter_of(None, model, actuator, None)
    leg = par.index[0]
    eqs = equilibria(model, settings.search).equilibria
    stable = [k for k, e in enumerate(eqs) if e.stable]
    for name, k in (("--from", start), ("--to", target)):
        if not 0 <= k < len(eqs):
            raise AnalysisError(f"{name} {k}: the spec has equilibria 0 to {len(eqs) - 1}")
        if not eqs[k].stable:
            raise AnalysisError(
                f"{name} {k}: equilibrium {k} is not stable (index {eqs[k].index}); the stable "
                f"ones are {', '.join(map(str, stable))}"
            )
    if start == target:
        raise AnalysisError(f"--from and --to are both {start}: nothing to transfer")
    qI, qJ = _rest_pose(eqs[start]), _rest_pose(eqs[target])
    qJ[2] = qI[2] + math.remainder(qJ[2] - qI[2], 2 * math.pi)
    wI, wJ = natural_frequencies(model, qI), natural_frequencies(model, qJ)
    w_max, w_min = max(wI[-1], wJ[-1]), min(wI[0], wJ[0])
    from mechsyn.dynamics.switching import switching

    rows = switching(
        model, [actuator], states=[start], settings=settings
    ).rows  # the quasi-static route, for the default bound
    need = [abs(r.fold_torque) for r in rows if r.fold_torque is not None]
    if max_torque is None:
        if not need:
            raise AnalysisError(
                f"equilibrium {start} meets no fold under A{leg + 1} in the default torque range; give --max-torque"
            )
        U, source = min(need), "the smallest fold torque of --from (what a quasi-static push needs)"
    else:
        if not (math.isfinite(max_torque) and max_torque > 0):
            raise AnalysisError(f"--max-torque {max_torque}: must be a positive number of N m")
        U, source = float(max_torque), "--max-torque"
    T0 = float(duration) if duration is not None else round(3 * 2 * math.pi / wI[0], 1)
    if not (math.isfinite(T0) and T0 > 0):
        raise AnalysisError(f"--duration {duration}: must be a positive number of s")
    ell = frame_of(model).ell
    rng = np.random.default_rng(seed)
    attempts, found, tried = [], None, []
    durations = [T0] if duration is not None else [T0, 2 * T0]  # a longer one when the first fails
    for m, T in enumerate(durations):
        sh = _Shooting(model, leg, qI, qJ, T, U, w_max, ell, w_min)
        for n, z0 in enumerate(_search(sh, w_max, rng)[:SEEDS]):
            z, miss = sh.newton(z0)
            entry = {"duration": T, "seed": n, "newton_defect": miss}
            if miss < TOL:
                entry["feasible_effort"] = sh.effort(z) * U**2 * T
                z, miss, its = sh.minimise(z)
                entry.update(minimised_effort=sh.effort(z) * U**2 * T, steps=its)
            entry["defect"] = miss
            attempts.append(entry)
            tried.append((z, miss, sh))
            if progress is not None:
                progress((m * SEEDS + n + 1) / (len(durations) * SEEDS))
            if miss < TOL:
                found = (z, miss, sh)
                break
        if found is not None:
            break
    best, _, sh = found if found is not None else min(tried, key=lambda r: r[1])
    T = sh.T
    X, u = sh.unpack(best)
    t = np.linspace(0.0, T, SEGMENTS + 1)
    final_error, verification = verify(model, settings, t, u, leg, qI, qJ, SETTLE * 2 * math.pi / wJ[0])
    reached = found is not None and verification.reached
    return TransferResult(
        mechanism=model.name,
        actuator=f"A{leg + 1}",
        start=start,
        to=target,
        start_pose=eqs[start].pose,
        target_pose=eqs[target].pose,
        t=t.tolist(),
        torque=u.tolist(),
        q=X[:, :3].tolist(),
        final_error=final_error,
        peak_torque=float(np.max(np.abs(u))),
        effort=float(sh.effort(best) * U**2 * T),
        status="reached" if reached else "not found",
        bounds=TransferBounds(U, source, T, SEGMENTS),
        verification=verification,
        quasi_static=_quasi_static(rows, target, u, T),
        attempts=attempts,
        model=model_summary(model),
    )


def _quasi_static(rows: list[SwitchRow], target: int, u: np.ndarray, T: float) -> QuasiStatic:
    """The switching table's rows of the start state, and the route to `target` among them compared with the
    dynamic profile (peak torque, time)."""
    route = [r for r in rows if r.after_release == target and r.held_torque is not None]
    best = min(route, key=lambda r: abs(r.held_torque or 0.0)) if route else None
    return QuasiStatic(
        rows,
        best is not None,
        RouteComparison(
            Route(float(np.max(np.abs(u))), T),
            None
            if best is None
            else Route(
                abs(best.held_torque or 0.0),
                best.hold_time or 0.0,
                "time under the held torque until the release (rest or end of first swing)",
            ),
        ),
    )


REACHED = 1e-4  # frame lengths (and rad): the simulated end is at J


def verify(
    model: SpringRPRModel,
    settings: SwitchSettings,
    t: np.ndarray,
    u: np.ndarray,
    leg: int,
    qI: np.ndarray,
    qJ: np.ndarray,
    settle: float,
) -> tuple[TransferError, TransferVerification]:
    """Simulate the profile with `mechsyn.dynamics.simulate` (as `simulate --torque-profile` does), then free
    for `settle` s: the distance to J at the profile's end and the largest after it."""
    from mechsyn.dynamics.simulate import simulate
    from mechsyn.statics.normalize import frame_of

    values = np.zeros((len(t), 3))
    values[:, leg] = u
    T = float(t[-1])
    per = 400  # samples over the profile; the settling time is a whole number of sample spacings
    extra = max(1, int(math.ceil(settle / T * per)))
    tol = {"rtol": settings.rtol, "atol": settings.atol}
    r = simulate(model, qI, np.zeros(3), T * (per + extra) / per, profile=(t, values), samples=per + extra + 1, **tol)
    times, q = np.array(r.t), np.array(r.q)
    pos = np.hypot(q[:, 0] - qJ[0], q[:, 1] - qJ[1])
    ang = np.abs(np.remainder(q[:, 2] - qJ[2] + math.pi, 2 * math.pi) - math.pi)
    at_end = min(per, len(times) - 1)
    after = np.arange(len(times)) >= at_end
    ell = frame_of(model).ell
    err = TransferError(float(pos[at_end]), float(ang[at_end]), float(np.max(pos[after])), float(np.max(ang[after])))
    reached = r.status == "completed" and err.position_after < REACHED * ell and err.angle_after < REACHED
    return err, TransferVerification(
        r.status, float(times[-1] - T), times.tolist(), q.tolist(), r.energy_drift, reached
    )


def profile_csv(result: TransferResult) -> str:
    """The profile as the CSV `mechsyn simulate --torque-profile` reads: t,T1,T2,T3 (s, N m)."""
    leg = int(result.actuator[1]) - 1
    lines = ["t,T1,T2,T3"]
    for t, u in zip(result.t, result.torque):
        row = [0.0, 0.0, 0.0]
        row[leg] = u
        lines.append(",".join(repr(float(v)) for v in [t, *row]))
    return "\n".join(lines) + "\n"
