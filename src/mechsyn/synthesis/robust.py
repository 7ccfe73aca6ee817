"""Robust synthesis: the design whose target states have the largest smallest energy barrier, or lie
farthest from a fold, with the targets kept stable equilibria.

Theory: [theory/robust-synthesis.md](../../../docs/theory/robust-synthesis.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, NamedTuple

import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import derivatives, equilibrium_near
from mechsyn.synthesis.objectives import Objective
from mechsyn.synthesis.stable_states import (
    InvalidDesign,
    Layout,
    Memo,
    Request,
    _batch,
    _Constraints,
    _nearest,
    _OutOfWork,
    _polish,
    apply,
    candidate_check,
    layout,
    stencil,
)

OUTER = 30  # trust-region rounds, at most
INNER = 60  # SLSQP iterations per round, at most
FIRST_RADIUS = 0.05  # the first trust region: this x each parameter's scale (Layout.scale) about the design
SMALLEST_RADIUS = 1e-4  # the rounds stop when the region has shrunk below this
GAIN = 0.01  # a round is kept when it raises the objective by this relative amount
FOLD_STEP = 1e-4  # relative central-difference step of a parameter in the fold sensitivities
DESIGN_STEP = 1e-6  # central-difference step (x Layout.scale) of the constraints' Jacobians
TINY = (
    1e-14  # below this (barrier / (k_ref ell^2), or fold distance) the logarithm of the objective is continued linearly
)


@dataclass(frozen=True)
class Goal:
    """The robustness asked for: the objective, and optional floors on the smallest barrier (J) and on the
    smallest relative distance to a fold."""

    objective: Objective = Objective.barrier
    min_barrier: float | None = None
    min_tolerance: float | None = None

    @property
    def active(self) -> bool:
        return self.objective is not Objective.margin or self.min_barrier is not None or self.min_tolerance is not None


@dataclass(frozen=True)
class Assessment:
    """A design's robustness, measured on its complete equilibrium set: per target its equilibrium id, its
    connections (saddle id, saddle pose (m, m, rad), barrier J) and lowest barrier (inf when no saddle
    joins it to another stable state); the first-order fold distance estimate of every target; the number
    of stable states besides the targets; `folds`: whether the fold distances are the continuation's (else
    first-order estimates)."""

    ids: list[int | None]
    connections: list[list[tuple[int, np.ndarray, float]]]
    barriers: list[float]
    tolerances: list[float]
    extra_stable: int
    folds: bool = False

    @property
    def barrier(self) -> float:
        return min(self.barriers, default=math.inf)

    @property
    def tolerance(self) -> float:
        return min(self.tolerances, default=math.inf)


@dataclass(frozen=True)
class Refined:
    """The refined design and what the rounds did (`status`: "improved", "kept": no round gained, or
    "skipped": nothing to raise, with `reason`)."""

    model: SpringRPRModel
    status: str
    rounds: int
    iterations: int
    start: Assessment
    final: Assessment
    reason: str = ""


# --- the fold sensitivities: every stiffness, free length and anchor coordinate -------------------------


def _all_layout(model: SpringRPRModel, req: Request) -> Layout:
    return layout(model, replace(req, vary="all", anchor_box=1.0))


def _parameter_scales(lay: Layout, theta: np.ndarray, ell: float) -> np.ndarray:
    """What a relative change is relative to: the value for a stiffness or free length, the frame length
    for an anchor coordinate. theta (M, 18) -> (M, 18)."""
    is_anchor = np.array([n[0] in "AP" for n in lay.names])
    return np.where(is_anchor, ell, np.abs(theta))


def fold_sensitivities(
    model: SpringRPRModel, lay: Layout, theta: np.ndarray, Q: np.ndarray, ell: float
) -> tuple[np.ndarray, np.ndarray]:
    """(lam (M, n), s (M, n, P)): the least eigenvalue of S H S (N/m) at each target pose of each design
    theta (M, P) (the `_all_layout` parameters), and its total derivative along the equilibrium branch
    with respect to the relative change of each parameter (N/m per unit relative change).

    The branch's tangent dq/dp = -H^-1 d(grad V)/dp moves the pose with the parameter, so s is the rate at
    which the target state's stability is lost; lam / |s| estimates to first order the relative change
    that brings it to a fold. Central differences of step FOLD_STEP in the relative parameter."""
    M, P = theta.shape
    S = np.array([1.0, 1.0, 1.0 / ell])
    b0 = _batch(model, lay, theta)
    with np.errstate(all="ignore"):
        _, _, H0 = derivatives(b0, Q)  # type: ignore[arg-type]  # a _Batch has the model's arrays
        lam0 = np.linalg.eigvalsh(H0 * S[:, None] * S[None, :])[..., 0]  # (M, n)
        h = FOLD_STEP * _parameter_scales(lay, theta, ell)  # (M, P)
        steps = np.einsum("mp,pq->mpq", h, np.eye(P))  # (M, P, P)
        shifted = np.concatenate([theta[:, None] + steps, theta[:, None] - steps])  # (2M, P, P)
        bh = _batch(model, lay, shifted.reshape(-1, P))  # 2 M P models
        g = derivatives(bh, Q)[1].reshape(2, M, P, len(Q), 3)  # type: ignore[arg-type]
        dg = (g[0] - g[1]) / (2 * h[:, :, None, None])  # (M, P, n, 3)
        dq = -np.linalg.solve(H0[:, None], dg[..., None])[..., 0]  # (M, P, n, 3)
        moved = np.concatenate([Q + h[:, :, None, None] * dq, Q - h[:, :, None, None] * dq])  # (2M, P, n, 3)
        Hh = derivatives(bh, moved.reshape(2 * M * P, len(Q), 3))[2]  # type: ignore[arg-type]  # (2 M P, n, 3, 3)
        lam = np.linalg.eigvalsh(np.where(np.isfinite(Hh), Hh, 0.0) * S[:, None] * S[None, :])[..., 0]
        lam = lam.reshape(2, M, P, len(Q))
        s = (lam[0] - lam[1]) / (2 * FOLD_STEP)  # (M, P, n)
    return lam0, np.moveaxis(s, 1, 2)


def tolerance_estimates(model: SpringRPRModel, req: Request, design: SpringRPRModel, ell: float) -> list[float]:
    """Per target: the first-order relative distance to the nearest fold, min over the parameters of
    lam / |s| (`fold_sensitivities`); 0 when a target is not stable."""
    lay = _all_layout(model, req)
    theta = _values(lay, design)[None]
    lam, s = fold_sensitivities(model, lay, theta, req.targets, ell)
    out = []
    for j in range(len(req.targets)):
        if not lam[0, j] > 0:
            out.append(0.0)
            continue
        worst = float(np.max(np.abs(s[0, j])))
        out.append(math.inf if worst == 0 else float(lam[0, j]) / worst)
    return out


def _values(lay: Layout, model: SpringRPRModel) -> np.ndarray:
    """The layout's parameter vector of `model`."""
    out = []
    for name in lay.names:
        i = int(name[1])
        if name[0] == "k":
            out.append(float(model.stiffness[i]))
        elif name[0] == "L":
            out.append(float(model.free_length[i]))
        else:
            arr = model.base if name[0] == "A" else model.platform
            out.append(float(arr[i, int(name[2])]))
    return np.array(out)


# --- the complete set's view of a design ---------------------------------------------------------------


Evaluate = Callable[[SpringRPRModel], list]  # a design -> its complete equilibrium set (records)


def fold_distances(design: SpringRPRModel, req: Request, ell: float) -> list[float]:
    """Per target: the relative distance to its nearest fold over every stiffness, free length and anchor
    coordinate, by continuation (`mechsyn.synthesis.stable_states.robustness`); inf when none is in range."""
    from mechsyn.synthesis.stable_states import robustness

    out = []
    for q in req.targets:
        near = robustness(design, q, ell).nearest
        out.append(math.inf if near is None else abs(float(near.relative_change)))
    return out


def assess(
    model: SpringRPRModel, req: Request, design: SpringRPRModel, ell: float, evaluate: Evaluate, folds: bool = False
) -> Assessment:
    """The robustness of `design` (the module's theory page), on its complete set and quick landscape; the fold
    distances by continuation with `folds` (else their first-order estimates)."""
    from mechsyn.statics.barriers import landscape

    records = evaluate(design)
    land = landscape(design, records, quick=True)
    by_id = {e.id: e for e in records}
    stable = [e for e in records if e.stable]
    ids: list[int | None] = []
    for q in req.targets:
        near = [(e, _nearest(q[None], e.pose, ell)[1]) for e in stable]
        e, d = min(near, key=lambda t: t[1]) if near else (None, math.inf)
        ids.append(e.id if e is not None and d <= 1e-6 * ell else None)
    # a saddle whose other descent failed (a spring through zero length) still leads out of a basin
    one_sided = [(d.saddle, a) for d in land.saddles for a in d.reaches or []]
    connections, barriers = [], []
    for ident in ids:
        out = {c.saddle for c in land.barriers if c.from_ == ident} | {s for s, a in one_sided if a == ident}
        mine = (
            [(s, by_id[s].pose.array, by_id[s].energy - by_id[ident].energy) for s in sorted(out)]
            if ident is not None
            else []
        )
        connections.append(mine)
        if ident is None:
            barriers.append(0.0)
        elif mine:
            barriers.append(min(b for _, _, b in mine))
        else:  # no known way out: none when it is the only stable state, else not known (no credit)
            barriers.append(math.inf if len(stable) == 1 else 0.0)
    extra = sum(1 for e in stable if e.id not in ids)
    tolerances = fold_distances(design, req, ell) if folds else tolerance_estimates(model, req, design, ell)
    return Assessment(ids, connections, barriers, tolerances, extra, folds)


# --- one trust-region round ---------------------------------------------------------------------------


class _Saddles:
    """V(saddle) - V(target) of every (target, saddle) connection of a round as functions of the design:
    each saddle followed by Newton from its last pose; the Jacobian by the envelope theorem (grad_q V = 0
    at the saddle, and the target pose is fixed), d/dx V(q_s(x); x) = dV/dx at fixed q_s, by central
    differences at fixed poses in one batched evaluation."""

    def __init__(
        self,
        model: SpringRPRModel,
        lay: Layout,
        Q: np.ndarray,
        pairs: list[tuple[int, np.ndarray]],
        ell: float,
        k_ref: float,
    ):
        self.model, self.lay, self.Q, self.ell = model, lay, Q, ell
        self.targets = np.array([j for j, _ in pairs], int)
        self.poses = np.array([q for _, q in pairs], float).reshape(-1, 3)
        self.scale = k_ref * ell**2  # J
        self.at = Memo(self._stencil)

    def _follow(self, x: np.ndarray) -> np.ndarray:
        m = apply(self.model, self.lay, x)
        k = float(np.max(m.stiffness))
        for a, q in enumerate(self.poses):
            qq = equilibrium_near(
                m, q, maxit=30, step_abs=(1e-14 * self.ell, 1e-14 * self.ell, 1e-14), g_tol=1e-10 * k * self.ell
            )
            # a saddle Newton cannot follow keeps its last pose (the round's result is measured again anyway)
            if qq is not None and np.hypot(*(qq[:2] - q[:2])) <= 0.05 * self.ell:
                self.poses[a] = qq
        return self.poses.copy()

    def _stencil(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        poses = self._follow(x)
        n = len(x)
        h = DESIGN_STEP * self.lay.scale
        X = stencil(x, h)
        b = _batch(self.model, self.lay, X)
        with np.errstate(all="ignore"):
            Vs = derivatives(b, poses)[0]  # type: ignore[arg-type]  # (2n + 1, pairs)
            Vt = derivatives(b, self.Q[self.targets])[0]  # type: ignore[arg-type]
        val = (Vs - Vt) / self.scale
        return val[0], ((val[1 : n + 1] - val[n + 1 :]) / (2 * h[:, None])).T


class _Folds:
    """lam_j -/+ tau s_jp >= 0 for every target j and parameter p (the fold distance of each target at
    least tau, to first order), scaled by k_ref; the Jacobian in x by central differences."""

    def __init__(self, model: SpringRPRModel, lay: Layout, all_lay: Layout, Q: np.ndarray, ell: float, k_ref: float):
        self.model, self.lay, self.all_lay, self.Q, self.ell, self.k_ref = model, lay, all_lay, Q, ell, k_ref
        self.at = Memo(self._stencil)

    def _stencil(self, x: np.ndarray) -> tuple:
        n = len(x)
        h = 1e-5 * self.lay.scale
        X = stencil(x, h)
        theta = np.array([_values(self.all_lay, apply(self.model, self.lay, xx)) for xx in X])
        lam, s = fold_sensitivities(self.model, self.all_lay, theta, self.Q, self.ell)
        lam = lam[..., None] / self.k_ref  # (2n + 1, targets, 1)
        s = s / self.k_ref  # (2n + 1, targets, P)
        dlam = (lam[1 : n + 1] - lam[n + 1 :]) / (2 * h[:, None, None])
        ds = (s[1 : n + 1] - s[n + 1 :]) / (2 * h[:, None, None])
        return lam[0], s[0], np.moveaxis(dlam, 0, -1), np.moveaxis(ds, 0, -1)

    def constraint(self, x: np.ndarray, tau: float) -> np.ndarray:
        lam, s, _, _ = self.at(x)
        return np.concatenate([(lam - tau * s).ravel(), (lam + tau * s).ravel()])

    def jacobian(self, x: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray]:
        """(d/dx (n_c, n), d/dtau (n_c,))."""
        lam, s, dlam, ds = self.at(x)
        n = len(x)
        jx = np.concatenate([(dlam - tau * ds).reshape(-1, n), (dlam + tau * ds).reshape(-1, n)])
        jt = np.concatenate([(-s).ravel(), s.ravel()])
        return jx, jt


def _round(
    model: SpringRPRModel,
    lay: Layout,
    req: Request,
    goal: Goal,
    x: np.ndarray,
    radius: float,
    now: Assessment,
    ell: float,
) -> tuple[np.ndarray, int]:
    """One SLSQP solve in the trust region |x - x_k| <= radius x scale: maximise t, the objective's
    smallest value (barrier in k_ref ell^2, or fold distance), with the targets stable equilibria and the
    floors of `goal`; (the new x, its iterations)."""
    from scipy.optimize import minimize

    k_ref = float(model.stiffness.max())
    cons = _Constraints(model, lay, req.targets, req, ell)
    n = len(x)
    pairs = [(j, q) for j, mine in enumerate(now.connections) for _, q, _ in mine]
    saddles = _Saddles(model, lay, req.targets, pairs, ell, k_ref) if pairs else None
    folds = _Folds(model, lay, _all_layout(model, req), req.targets, ell, k_ref)
    E = k_ref * ell**2

    def xs(y):
        return y[:n]

    constraints: list[dict] = []
    for c in cons.scipy():
        f, J = c["fun"], c["jac"]
        constraints.append(
            {
                "type": c["type"],
                "fun": (lambda y, f=f: f(y[:n])),
                "jac": (lambda y, J=J: np.hstack([J(y[:n]), np.zeros((len(J(y[:n])), 1))])),
            }
        )
    obj = goal.objective
    if saddles is not None and obj is Objective.barrier:
        # t = log(barrier / E): the barrier shrinks like (distance to a fold)^(3/2), so its logarithm keeps
        # the step sizes of a design near a fold and of one far from it alike
        def log_barrier(y):
            v, J = saddles.at(xs(y))
            u = np.maximum(v, TINY)
            val = np.where(v >= TINY, np.log(u), math.log(TINY) + (v - TINY) / TINY)
            return val, J / u[:, None]

        constraints.append(
            {
                "type": "ineq",
                "fun": lambda y: log_barrier(y)[0] - y[n],
                "jac": lambda y: np.hstack([log_barrier(y)[1], -np.ones((len(pairs), 1))]),
            }
        )
    if saddles is not None and goal.min_barrier is not None:
        floor = goal.min_barrier / E
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda y: saddles.at(xs(y))[0] - floor,
                "jac": lambda y: np.hstack([saddles.at(xs(y))[1], np.zeros((len(pairs), 1))]),
            }
        )
    if obj is Objective.tolerance:
        # t = log(fold distance), for the same reason
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda y: folds.constraint(xs(y), math.exp(y[n])),
                "jac": lambda y: np.hstack(
                    [
                        folds.jacobian(xs(y), math.exp(y[n]))[0],
                        math.exp(y[n]) * folds.jacobian(xs(y), math.exp(y[n]))[1][:, None],
                    ]
                ),
            }
        )
    if goal.min_tolerance is not None and obj is not Objective.tolerance:
        tau = goal.min_tolerance
        constraints.append(
            {
                "type": "ineq",
                "fun": lambda y: folds.constraint(xs(y), tau),
                "jac": lambda y: np.hstack(
                    [folds.jacobian(xs(y), tau)[0], np.zeros((len(folds.constraint(xs(y), tau)), 1))]
                ),
            }
        )
    lo = np.maximum(lay.lower, x - radius * lay.scale)
    hi = np.minimum(lay.upper, x + radius * lay.scale)
    if obj is Objective.barrier:
        t0 = math.log(max(min(now.barrier / E, 10.0), TINY)) if saddles is not None else 0.0
    elif obj is Objective.tolerance:
        t0 = math.log(max(min(now.tolerance, 10.0), TINY))
    else:
        t0 = 0.0
    if obj is Objective.margin:  # the floors alone: the least change that meets them
        fun = lambda y: float(np.sum(((y[:n] - x) / lay.scale) ** 2))  # noqa: E731
        grad = lambda y: np.append(2 * (y[:n] - x) / lay.scale**2, 0.0)  # noqa: E731
    else:
        fun = lambda y: -float(y[n])  # noqa: E731
        grad = lambda y: np.append(np.zeros(n), -1.0)  # noqa: E731
    with np.errstate(all="ignore"):
        res = minimize(
            fun,
            np.append(x, t0),
            jac=grad,
            method="SLSQP",
            bounds=list(zip(lo, hi)) + [(None, None)],
            constraints=constraints,
            options={"maxiter": INNER, "ftol": 1e-8},
        )
    y = np.clip(res.x[:n], lay.lower, lay.upper)
    return _polish(model, lay, y, cons), int(res.nit)


def _admissible(model: SpringRPRModel, lay: Layout, req: Request, x: np.ndarray, ell: float) -> bool:
    """The targets are equilibria to round-off and stable with the margin, inside the bounds, every spring
    of some length there."""
    valid, mg = candidate_check(apply(model, lay, x), lay, x, req.targets, ell, float(model.stiffness.max()))
    return bool(valid and np.all(mg >= req.margin * (1 - 1e-9)))


def _score(goal: Goal, a: Assessment, E: float) -> float:
    """The objective's value of an assessment (larger is better); floors not met count first."""
    if any(i is None for i in a.ids):
        return -math.inf
    short = 0.0
    if goal.min_barrier is not None:
        short += max(0.0, goal.min_barrier - a.barrier) / E
    if goal.min_tolerance is not None:
        short += max(0.0, goal.min_tolerance - a.tolerance)
    if goal.objective is Objective.barrier:
        value = min(a.barrier / E, 10.0)
    elif goal.objective is Objective.tolerance:
        value = min(a.tolerance, 10.0)
    else:
        value = 0.0
    return value - 1e3 * short


def refine(
    given: SpringRPRModel,
    req: Request,
    design: SpringRPRModel,
    goal: Goal,
    ell: float,
    evaluate: Evaluate,
    progress=None,
) -> Refined:
    """Raise the robustness of `design` (a solution of `req` for the spec's model `given`) by trust-region
    rounds of SLSQP (the module's theory page); each round's design is kept only when its complete set, barriers
    and fold distances, measured again, are better and the request (targets, margin, `only`) still holds.

    The tolerance objective first raises the barriers (a fold is where a saddle meets a target state, so a
    high barrier keeps folds away, and the barrier's rounds are cheap), then the fold distances themselves."""
    ctx = _Context(given, req, ell, evaluate)
    if goal.objective is Objective.tolerance:
        half = None if progress is None else (lambda f, m="": progress(0.5 * f, m))
        first = _refine(ctx, design, replace(goal, objective=Objective.barrier), half)
        rest = None if progress is None else (lambda f, m="": progress(0.5 + 0.5 * f, m))
        second = _refine(ctx, first.model, goal, rest)
        start = assess(given, req, design, ell, evaluate, True) if first.status == "improved" else second.start
        better = second.final.tolerance > start.tolerance * (1 + GAIN)
        if not better:
            return Refined(
                design, "kept", first.rounds + second.rounds, first.iterations + second.iterations, start, start
            )
        return Refined(
            second.model,
            "improved",
            first.rounds + second.rounds,
            first.iterations + second.iterations,
            start,
            second.final,
        )
    return _refine(ctx, design, goal, progress)


class _Context(NamedTuple):
    """What every round of `refine` reads: the spec's model, the request, the length scale (m), the evaluator."""

    given: SpringRPRModel
    req: Request
    ell: float
    evaluate: Evaluate


def _refine(ctx: _Context, design: SpringRPRModel, goal: Goal, progress=None) -> Refined:
    given, req, ell, evaluate = ctx
    lay = layout(given, req)
    x = _values(lay, design)
    E = float(given.stiffness.max()) * ell**2
    # the fold distances that decide a round are the continuation's whenever they are asked for: the first-order
    # estimates steer SLSQP but can miss a fold that a nearby saddle brings on suddenly
    true_folds = goal.objective is Objective.tolerance or goal.min_tolerance is not None
    start = now = assess(given, req, design, ell, evaluate, true_folds)
    if goal.objective is Objective.barrier and not any(now.connections) and goal.min_tolerance is None:
        return Refined(
            design,
            "skipped",
            0,
            0,
            start,
            now,
            "no saddle joins a target to another stable state: there is no barrier to raise",
        )
    radius, rounds, iterations, gained = FIRST_RADIUS, 0, 0, False
    best = _score(goal, now, E)
    while rounds < OUTER and radius >= SMALLEST_RADIUS:
        if goal.objective is Objective.margin and best >= 0:
            break  # the floors are met: the least change is found
        if progress is not None:
            progress(rounds / OUTER, f"robustness round {rounds + 1} ({goal.objective.value})")
        rounds += 1
        try:
            cand, nit = _round(given, lay, req, goal, x, radius, now, ell)
        except (_OutOfWork, np.linalg.LinAlgError):
            radius /= 4
            continue
        iterations += nit
        ok = _admissible(given, lay, req, cand, ell)
        try:
            after = assess(given, req, apply(given, lay, cand), ell, evaluate, true_folds) if ok else None
        except InvalidDesign:
            after = None
        if after is not None and (after.extra_stable == 0 or not req.only):
            score = _score(goal, after, E)
            if score > best + GAIN * max(abs(best), 1e-12):
                x, now, best, gained = cand, after, score, True
                radius = min(2 * radius, 0.5)
                continue
        radius /= 4
    return Refined(apply(given, lay, x), "improved" if gained else "kept", rounds, iterations, start, now)
