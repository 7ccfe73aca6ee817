"""Synthesis of a spring 3-RPR: springs and anchors that make given poses stable equilibria.
Theory: [theory/synthesis.md](../../../docs/theory/synthesis.md#stable-state-synthesis).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from mechsyn.errors import AnalysisError
from mechsyn.model.geometry import Pose, frozen
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.energy import energy_gradient_hessian, length_derivatives, load_derivatives
from mechsyn.statics.equilibria import EquilibriaResult
from mechsyn.statics.normalize import frame_of
from mechsyn.synthesis.objectives import DEFAULT, Objective

if TYPE_CHECKING:
    from mechsyn.synthesis.robust import Goal

MIN_LENGTH = 1e-3  # spring length at a target, at least, in frame lengths
STARTS = 24  # nonlinear starts (the given design first)
# The nonlinear search's work budget: batched constraint evaluations over all starts (each one 2n + 1
# parameter vectors). Two targets take ~3,000 on the shipped spec, three ~10,000; past the budget the search
# stops and returns the closest design it has, or says that none was found.
MAX_EVALUATIONS = 30_000
CANDIDATES = 16  # spring-family points tried for `only`
SEED = 12


class Infeasible(AnalysisError):
    """The request cannot be met; the message says why."""


class InvalidDesign(Exception):
    """A design the robustness rounds reached that is not a valid spec (the round is refused)."""


@dataclass(frozen=True)
class Request:
    targets: np.ndarray  # (n, 3) poses (m, m, rad)
    vary: str  # springs, anchors, all
    margin: float  # N/m, on S H S
    only: bool
    stiffness: tuple[float, float]  # N/m, for every spring
    free_length: tuple[float, float]  # m
    anchor_box: float  # m: each anchor coordinate within this of its given value
    payload_at_com: bool = True  # the spec's payload acts at the platform COM (which moves with the anchors)


@dataclass
class Outcome:
    model: SpringRPRModel
    status: str  # "ok" or "not met"
    iterations: int
    miss: str = ""
    margins: list[float] = field(default_factory=list)
    extra_stable: int = 0


def defaults(model: SpringRPRModel) -> dict:
    f = frame_of(model)
    return {
        "margin": 0.01 * f.k_ref,
        "stiffness": (0.1 * float(model.stiffness.min()), 10.0 * float(model.stiffness.max())),
        "free_length": (0.1 * float(model.free_length.min()), 10.0 * float(model.free_length.max())),
        "anchor_box": 0.5 * f.ell,
    }


def _scaled_hessians(model: SpringRPRModel, Q: np.ndarray, ell: float) -> np.ndarray:
    H = energy_gradient_hessian(model, Q)[2]
    S = np.diag([1.0, 1.0, 1.0 / ell])
    return S @ H @ S


def margins(model: SpringRPRModel, Q: np.ndarray, ell: float) -> np.ndarray:
    """Smallest eigenvalue of S H S at each target (N/m)."""
    return np.linalg.eigvalsh(_scaled_hessians(model, Q, ell))[:, 0]


# --- springs: the linear structure -------------------------------------------------------------------


@dataclass(frozen=True)
class LinearSystem:
    """The springs' affine structure at the targets: grad V = G z + b (3n,), S H S at target j =
    sum_c z_c Hs[j, c] + Hb[j] (n, 3, 3); b and Hb are the loads' (zero without loads)."""

    G: np.ndarray
    Hs: np.ndarray
    b: np.ndarray
    Hb: np.ndarray


def linear_system(model: SpringRPRModel, Q: np.ndarray, ell: float) -> LinearSystem:
    """The affine structure of grad V and S H S in z = (k_i, k_i L_i) at the targets Q (the module's theory page)."""
    t, g, C = length_derivatives(model, Q)  # g (n, 3 springs, 3), C (n, 3, 3, 3)
    n = len(Q)
    G = np.zeros((n, 3, 6))
    Hs = np.zeros((n, 6, 3, 3))
    S = np.diag([1.0, 1.0, 1.0 / ell])
    _, gb, Hb = load_derivatives(model, Q)
    for i in range(3):
        G[:, :, i] = t.l[:, i, None] * g[:, i]
        G[:, :, 3 + i] = -g[:, i]
        Hu = np.einsum("nj,nk->njk", g[:, i], g[:, i]) + t.l[:, i, None, None] * C[:, i]
        Hs[:, i] = S @ Hu @ S
        Hs[:, 3 + i] = -(S @ C[:, i] @ S)
    return LinearSystem(G.reshape(3 * n, 6), Hs, gb.reshape(3 * n), S @ Hb @ S)


def null_space(G: np.ndarray, tol: float = 1e-10) -> np.ndarray:
    _, sv, Vt = np.linalg.svd(G)
    rank = int(np.sum(sv > tol * (sv[0] if sv.size else 1.0)))
    return Vt[rank:].T


@dataclass(frozen=True)
class Family:
    """Every z = (k_i, k_i L_i) that makes the targets equilibria: z = zp + N y (N (6, d), d >= 0); the S H S
    terms as in `LinearSystem`."""

    zp: np.ndarray
    N: np.ndarray
    Hs: np.ndarray
    Hb: np.ndarray


def springs_family(model: SpringRPRModel, req: Request, ell: float) -> Family:
    """The solution family of the equilibrium conditions; Infeasible when only z = 0 solves them (no loads),
    or no z balances the loads."""
    ls = linear_system(model, req.targets, ell)
    if not all(np.all(np.isfinite(a)) for a in (ls.G, ls.Hs, ls.b, ls.Hb)):
        raise Infeasible("a target is too far from the anchors for the spring terms to be computed in double precision")
    N = null_space(ls.G)
    zp = np.zeros(6)
    if np.any(ls.b != 0):
        zp = np.linalg.lstsq(ls.G, -ls.b, rcond=None)[0]
        scale = max(float(np.max(np.abs(ls.b))), float(np.max(np.abs(ls.G @ np.abs(zp)))))
        if float(np.max(np.abs(ls.G @ zp + ls.b))) > 1e-9 * scale:
            raise Infeasible(
                f"with the anchors fixed, grad V at the targets is affine in (k_i, k_i L_i): "
                f"{ls.G.shape[0]} equations in 6 unknowns that no spring values solve, so the springs "
                "alone cannot balance the loads at every target; let the anchors vary (--vary anchors "
                "or all)"
            )
    elif N.shape[1] == 0:
        raise Infeasible(
            f"with the anchors fixed, grad V at the targets is linear and homogeneous in (k_i, k_i L_i): "
            f"{ls.G.shape[0]} equations in 6 unknowns of full rank, so only k = 0 makes every target an "
            "equilibrium; let the anchors vary (--vary anchors or all)"
        )
    return Family(zp, N, ls.Hs, ls.Hb)


SLACK = 1e-7  # relative: how far inside its bounds and margin the springs' program puts its solution


def _spring_solve(fam: Family, req: Request, objective: np.ndarray | None, z0: np.ndarray):
    """The semidefinite program over the family z = zp + N y within the bounds: max t subject to
    sum_c z_c Hs[j, c] + Hb[j] >= t I at every target j (objective None), or max objective . z subject to
    the same with t = margin; (z, smallest eigenvalue at the targets (N/m), solver iterations). Solved by
    cvxpy with Clarabel (an interior-point method: an SDP needs one; a local method like SLSQP only
    approaches its non-smooth eigenvalue). `z0` is unused: the program is convex, its optimum needs no
    start."""
    import cvxpy as cp

    N, d = fam.N, fam.N.shape[1]
    klo, khi = req.stiffness
    llo, lhi = req.free_length
    scale = max(abs(khi), 1.0)  # the program in units of the largest stiffness, N/m
    z: cp.Expression = cp.Constant(fam.zp / scale)
    if d:
        z = z + cp.Constant(N) @ cp.Variable(d)
    t = cp.Variable()
    k, w = z[:3], z[3:]
    # the bounds and the margin tightened by SLACK, so that the interior-point solution (accurate to about
    # 1e-9 relative) meets them as given
    lo, hi = 1 + SLACK, 1 - SLACK
    cons = [k >= lo * klo / scale, k <= hi * khi / scale, w >= lo * llo * k, w <= hi * lhi * k]
    eye = np.eye(3)
    for j in range(len(fam.Hs)):
        M = sum(z[c] * fam.Hs[j, c] for c in range(6)) + fam.Hb[j] / scale
        cons.append(0.5 * (M + M.T) - (t if objective is None else lo * req.margin / scale) * eye >> 0)
    goal = cp.Maximize(t if objective is None else cp.sum(cp.multiply(objective, z)))
    prob = cp.Problem(goal, cons)
    with warnings.catch_warnings():  # an inaccurate solve is judged below, by the bounds and the eigenvalues
        warnings.simplefilter("ignore")
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
    if prob.status not in (cp.OPTIMAL, cp.OPTIMAL_INACCURATE) or z.value is None:
        return z0, -math.inf, int(prob.solver_stats.num_iters or 0)
    zv = scale * np.asarray(z.value, float).reshape(6)
    lam = np.linalg.eigvalsh(np.einsum("c,ncjk->njk", zv, fam.Hs) + fam.Hb)[:, 0]
    return zv, float(np.min(lam)), int(prob.solver_stats.num_iters or 0)


def _feasible_z(z: np.ndarray, req: Request, tol: float = 1e-9) -> bool:
    k, w = z[:3], z[3:]
    klo, khi = req.stiffness
    llo, lhi = req.free_length
    return bool(
        np.all(k >= klo * (1 - tol))
        and np.all(k <= khi * (1 + tol))
        and np.all(w >= llo * k * (1 - tol))
        and np.all(w <= lhi * k * (1 + tol))
    )


def _with_springs(model: SpringRPRModel, z: np.ndarray) -> SpringRPRModel:
    k = np.clip(z[:3], 1e-300, None)
    return replace(model, stiffness=frozen(k), free_length=frozen(z[3:] / k))


def synthesize_springs(model: SpringRPRModel, req: Request, ell: float, accept) -> Outcome:
    fam = springs_family(model, req, ell)
    z0 = np.concatenate([model.stiffness, model.stiffness * model.free_length])
    z, t, it = _spring_solve(fam, req, None, z0)
    if not _feasible_z(z, req) or t < req.margin:
        raise Infeasible(
            f"with the anchors fixed, the best the springs can do within the bounds is a smallest "
            f"scaled Hessian eigenvalue of {t:.4g} N/m at the targets, below the margin {req.margin:.4g} "
            "N/m (or no positive stiffness and free length fits the bounds); let the anchors vary, widen "
            "the bounds or lower --margin"
        )
    candidates = [z]
    rng = np.random.default_rng(SEED)
    if not req.only:
        m = _with_springs(model, z)
        return Outcome(m, "ok", it, margins=margins(m, req.targets, ell).tolist())
    if req.only:
        for _ in range(CANDIDATES):
            zc, tc, n = _spring_solve(fam, req, rng.normal(size=6), z)
            it += n
            if _feasible_z(zc, req) and tc >= req.margin * (1 - 1e-9):
                candidates.append(zc)
    best = None
    for zc in candidates:
        m = _with_springs(model, zc)
        extra = accept(m)
        if extra == 0:
            return Outcome(m, "ok", it, margins=margins(m, req.targets, ell).tolist())
        if best is None or extra < best[1]:
            best = (m, extra)
    assert best is not None  # candidates is never empty
    m, extra = best
    return Outcome(
        m,
        "not met",
        it,
        miss=f"{extra} stable equilibria besides the targets remain in the closest design",
        margins=margins(m, req.targets, ell).tolist(),
        extra_stable=extra,
    )


# --- anchors (and springs): nonlinear ----------------------------------------------------------------


@dataclass(frozen=True)
class Layout:
    """Which entries of (k (3), L (3), A (3, 2), P (3, 2)) vary: a flat parameter vector and its bounds."""

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    x0: np.ndarray
    scale: np.ndarray
    at_com: tuple[bool, bool] = (True, True)  # which load forces (payload, weight) act at the platform COM


def layout(model: SpringRPRModel, req: Request) -> Layout:
    rows: list[tuple[str, float, float, float, float]] = []  # name, lower, upper, start, scale
    if req.vary in ("springs", "all"):
        for tag, bounds, values in (("k", req.stiffness, model.stiffness), ("L", req.free_length, model.free_length)):
            for i in range(3):
                rows.append((f"{tag}{i}", *bounds, float(np.clip(values[i], *bounds)), float(values.max())))
    if req.vary in ("anchors", "all"):
        for arr, tag in ((model.base, "A"), (model.platform, "P")):
            for i in range(3):
                for c in range(2):
                    v = float(arr[i, c])
                    rows.append((f"{tag}{i}{c}", v - req.anchor_box, v + req.anchor_box, v, req.anchor_box))
    names, lo, hi, x0, sc = zip(*rows)
    return Layout(tuple(names), np.array(lo), np.array(hi), np.array(x0), np.array(sc), (req.payload_at_com, True))


def loads_with(model: SpringRPRModel, lay: Layout, P: np.ndarray) -> np.ndarray:
    """The model's load forces (..., 2, 4) for platform anchors P (..., 3, 2): where P differs from the model's,
    the platform is another plate whose COM is the new anchors' centroid (as `spec_with` writes it), and the
    forces at the COM (the weight, and the payload when the spec puts it there) move with it."""
    P = np.asarray(P, float)
    forces = np.broadcast_to(np.asarray(model.forces, float), P.shape[:-2] + (2, 4)).copy()
    moved = np.any(P != np.asarray(model.platform, float), axis=(-2, -1))
    com = P.mean(axis=-2)
    for f, follows in enumerate(lay.at_com):
        if follows:
            forces[..., f, 2:] = np.where(moved[..., None], com, forces[..., f, 2:])
    return forces


def apply(model: SpringRPRModel, lay: Layout, x: np.ndarray) -> SpringRPRModel:
    k, L = np.array(model.stiffness, float), np.array(model.free_length, float)
    A, P = np.array(model.base, float), np.array(model.platform, float)
    for name, v in zip(lay.names, x):
        if name[0] == "k":
            k[int(name[1])] = v
        elif name[0] == "L":
            L[int(name[1])] = v
        elif name[0] == "A":
            A[int(name[1]), int(name[2])] = v
        else:
            P[int(name[1]), int(name[2])] = v
    springs = replace(model, stiffness=frozen(k), free_length=frozen(L))
    if np.any(P != np.asarray(model.platform, float)):  # another plate: its COM and inertia the defaults (spec_with)
        springs = replace(springs, com_default=True, inertia_default=True)
    return springs.with_anchors(A, P)


def _residual(model: SpringRPRModel, Q: np.ndarray, k_ref: float, ell: float) -> np.ndarray:
    g = energy_gradient_hessian(model, Q)[1]
    return (g * np.array([1.0, 1.0, 1.0 / ell])).ravel() / (k_ref * ell)


@dataclass(frozen=True)
class _Batch:
    """Many models at once, as the energy functions accept them: arrays with leading axes (m, 1)."""

    base: np.ndarray
    platform: np.ndarray
    stiffness: np.ndarray
    free_length: np.ndarray
    forces: np.ndarray  # (m, 1, 2, 4): each model's loads (`loads_with`)
    moment: float = 0.0


def _batch(model: SpringRPRModel, lay: Layout, X: np.ndarray) -> _Batch:
    m = len(X)
    k = np.tile(np.asarray(model.stiffness, float), (m, 1))
    L = np.tile(np.asarray(model.free_length, float), (m, 1))
    A = np.tile(np.asarray(model.base, float), (m, 1, 1))
    P = np.tile(np.asarray(model.platform, float), (m, 1, 1))
    for c, name in enumerate(lay.names):
        if name[0] == "k":
            k[:, int(name[1])] = X[:, c]
        elif name[0] == "L":
            L[:, int(name[1])] = X[:, c]
        elif name[0] == "A":
            A[:, int(name[1]), int(name[2])] = X[:, c]
        else:
            P[:, int(name[1]), int(name[2])] = X[:, c]
    return _Batch(
        A[:, None], P[:, None], k[:, None], L[:, None], loads_with(model, lay, P)[:, None], float(model.moment)
    )


class Memo:
    """The values of the last few parameter vectors: SLSQP asks for a constraint and its Jacobian at the same x,
    and both come from one batched evaluation."""

    def __init__(self, compute: Callable[[np.ndarray], Any]):
        self.compute = compute
        self._cache: dict[bytes, Any] = {}

    def __call__(self, x: np.ndarray) -> Any:
        key = x.tobytes()
        if key not in self._cache:
            if len(self._cache) > 64:
                self._cache.clear()
            self._cache[key] = self.compute(x)
        return self._cache[key]


def stencil(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """x (n,) and its central-difference neighbours x +- h_i e_i: rows (2n + 1, n), x first."""
    return np.vstack([x[None], x + np.diag(h), x - np.diag(h)])


class _Constraints:
    """grad V at the targets (scaled), margins and spring lengths of many parameter vectors per call; the
    Jacobians by central differences, every perturbed vector in one batched evaluation."""

    def __init__(self, model: SpringRPRModel, lay: Layout, Q: np.ndarray, req: Request, ell: float):
        self.model, self.lay, self.Q, self.req, self.ell = model, lay, Q, req, ell
        self.k_ref = float(model.stiffness.max())
        self.S = np.array([1.0, 1.0, 1.0 / ell])
        self.loaded = model.loaded
        self._at = Memo(self._stencil)
        self.evaluations = 0

    def values(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        self.evaluations += 1
        if self.evaluations > MAX_EVALUATIONS:
            raise _OutOfWork
        b = _batch(self.model, self.lay, X)
        with np.errstate(all="ignore"):
            t, g, C = length_derivatives(b, self.Q)  # type: ignore[arg-type]  # a _Batch has the model's arrays
            k = b.stiffness
            grad = np.einsum("...i,...ij->...j", k * t.e, g)
            H = np.einsum("...i,...ij,...ik->...jk", k, g, g) + np.einsum("...i,...ijk->...jk", k * t.e, C)
            if self.loaded:
                _, gl, Hl = load_derivatives(b, self.Q)  # type: ignore[arg-type]
                grad, H = grad + gl, H + Hl
            Hs = H * self.S[:, None] * self.S[None, :]
            lam = np.linalg.eigvalsh(np.where(np.isfinite(Hs), Hs, 0.0))[..., 0]
        res = (grad * self.S).reshape(len(X), -1) / (self.k_ref * self.ell)
        margin = (lam - self.req.margin) / self.k_ref
        length = t.l.reshape(len(X), -1) / self.ell - MIN_LENGTH
        return res, margin, length

    def _stencil(self, x: np.ndarray) -> tuple:
        n, h = len(x), 1e-7 * self.lay.scale
        vals = self.values(stencil(x, h))
        jac = tuple((v[1 : n + 1] - v[n + 1 :]).T / (2 * h) for v in vals)
        return tuple(v[0] for v in vals), jac

    def scipy(self) -> list[dict]:
        return [
            {"type": "eq", "fun": lambda x: self._at(x)[0][0], "jac": lambda x: self._at(x)[1][0]},
            {"type": "ineq", "fun": lambda x: self._at(x)[0][1], "jac": lambda x: self._at(x)[1][1]},
            {"type": "ineq", "fun": lambda x: self._at(x)[0][2], "jac": lambda x: self._at(x)[1][2]},
        ]


class _OutOfWork(Exception):
    """The nonlinear search used its work budget (MAX_EVALUATIONS)."""


def _polish(model: SpringRPRModel, lay: Layout, x: np.ndarray, cons: _Constraints) -> np.ndarray:
    """Minimum-norm Gauss-Newton on grad V(q_j) = 0."""
    for _ in range(20):
        r = cons.values(x[None])[0][0]
        if not np.all(np.isfinite(r)) or np.max(np.abs(r)) <= 1e-15:
            break
        J = cons._at(x)[1][0]
        x = x - np.linalg.lstsq(J, r, rcond=None)[0]
    return x


def candidate_check(
    m: SpringRPRModel, lay: Layout, x: np.ndarray, Q: np.ndarray, ell: float, k_ref: float
) -> tuple[bool, np.ndarray]:
    """(valid, margins) of the design m = apply(model, lay, x): valid when the targets Q are equilibria to
    round-off (grad V scaled by k_ref ell), x is inside the bounds, every spring is at least MIN_LENGTH frame
    lengths long at the targets and the margins (smallest eigenvalue of S H S at each target, N/m) are
    finite."""
    r = np.max(np.abs(_residual(m, Q, k_ref, ell)))
    inside = bool(np.all(x >= lay.lower - 1e-12 * lay.scale) and np.all(x <= lay.upper + 1e-12 * lay.scale))
    lengths_ok = bool(np.all(m.lengths(Q) >= MIN_LENGTH * ell * (1 - 1e-9)))
    mg = margins(m, Q, ell)
    return bool(r <= 1e-12 and inside and lengths_ok and np.all(np.isfinite(mg))), mg


def synthesize_nonlinear(model: SpringRPRModel, req: Request, ell: float, accept, progress=None) -> Outcome:
    from scipy.optimize import minimize

    lay = layout(model, req)
    Q = req.targets
    k_ref = float(model.stiffness.max())
    rng = np.random.default_rng(SEED)
    starts = [lay.x0] + [lay.lower + rng.random(len(lay.x0)) * (lay.upper - lay.lower) for _ in range(STARTS - 1)]
    bounds = list(zip(lay.lower, lay.upper))
    best, iterations, found = None, 0, []
    cons = _Constraints(model, lay, Q, req, ell)

    def obj(x):
        return float(np.sum(((x - lay.x0) / lay.scale) ** 2))

    def obj_jac(x):
        return 2 * (x - lay.x0) / lay.scale**2

    tried = 0
    for x0 in starts:
        if progress is not None:
            progress(tried / len(starts), f"start {tried + 1} of {len(starts)}")
        try:
            with np.errstate(all="ignore"):
                res = minimize(
                    obj,
                    x0,
                    jac=obj_jac,
                    method="SLSQP",
                    bounds=bounds,
                    constraints=cons.scipy(),
                    options={"maxiter": 200, "ftol": 1e-12},
                )
            iterations += res.nit
            x = _polish(model, lay, np.clip(res.x, lay.lower, lay.upper), cons)
        except _OutOfWork:
            break
        tried += 1
        m = apply(model, lay, x)
        valid, mg = candidate_check(m, lay, x, Q, ell, k_ref)
        if not valid:
            continue
        if np.min(mg) < req.margin * (1 - 1e-9):
            if best is None or np.min(mg) > best[1]:
                best = (m, float(np.min(mg)), None)
            continue
        extra = accept(m) if req.only else 0
        found.append((m, extra, mg))
        if extra == 0:
            return Outcome(m, "ok", iterations, margins=mg.tolist())
    budget = (
        f" (the search's work budget of {MAX_EVALUATIONS:,} evaluations ran out after {tried} of {STARTS} starts)"
        if tried < STARTS
        else ""
    )
    if found:
        m, extra, mg = min(found, key=lambda t: t[1])
        return Outcome(
            m,
            "not met",
            iterations,
            miss=f"{extra} stable equilibria besides the targets remain in the "
            f"closest design (of {len(found)} found){budget}",
            margins=mg.tolist(),
            extra_stable=extra,
        )
    if best is not None:
        m, least, _ = best
        return Outcome(
            m,
            "not met",
            iterations,
            miss=f"the targets are equilibria but the smallest scaled Hessian "
            f"eigenvalue reached is {least:.4g} N/m, below the margin {req.margin:.4g}{budget}",
            margins=margins(m, Q, ell).tolist(),
        )
    raise Infeasible(
        f"no design within the bounds makes every target an equilibrium ({tried} starts{budget}); "
        "widen synthesis.bounds (anchor_box, stiffness, free_length) or move the targets"
    )


# --- robustness ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Limit:
    """How far one parameter may change each way before the equilibrium stops being stable: relative changes
    (of `relative_to`: the value for a stiffness or free length, the frame length for an anchor coordinate),
    None when it stays stable over the range searched."""

    parameter: str
    value: float
    relative_to: float
    decrease: float | None = None
    increase: float | None = None
    # what the loss is each way: "LP" (a fold: the state vanishes) or "BP" (a branch point: it turns unstable
    # where other branches cross it), decided by the fold test against its round-off bound
    decrease_event: str | None = None
    increase_event: str | None = None


@dataclass(frozen=True)
class Fold:
    """The nearest loss of stability: the parameter, its relative change, its change (in its unit) and the
    event there ("LP" or "BP"; None when the state is not stable to start with)."""

    parameter: str
    relative_change: float
    change: float
    event: str | None = None


@dataclass(frozen=True)
class Robustness:
    """One target's stability limits over every stiffness, free length and anchor coordinate."""

    target: int  # the target's place among the requested ones
    pose: list[float]  # m, m, rad: the design's equilibrium at the target
    parameters: list[Limit]
    nearest: Fold | None


@dataclass(frozen=True)
class Achieved:
    """A target against the design: its nearest stable equilibrium (id in `equilibria`, pose, distance in m with
    phi counted as ell phi), the least eigenvalue of the scaled Hessian at the target (N/m) and its barrier (J)."""

    target: int
    target_pose: list[float]
    equilibrium: int | None
    pose: list[float] | None
    distance: float
    min_eigenvalue: float
    barrier: float | None = None
    barrier_to: int | None = None


@dataclass(frozen=True)
class SearchBounds:
    stiffness: list[float]  # N/m
    free_length: list[float]  # m
    anchor_box: float  # m


def robustness(model: SpringRPRModel, q: np.ndarray, ell: float, target: int = 0) -> Robustness:
    """For one stable equilibrium: for every stiffness, free length and anchor coordinate, the change (each
    sign) at which it stops being stable (`mechsyn.statics.continuation`), relative to the value for a
    stiffness (searched within a factor 10) or free length (down to 1 %, up to 10 x), and to the frame length
    ell for an anchor coordinate (within one frame length); the smallest of them."""
    from mechsyn.statics import symmetry
    from mechsyn.statics.continuation import Parameter, stability_limit

    mirrors = symmetry.mirrors(model)
    rows: list[Limit] = []
    nearest: Fold | None = None
    plan = [
        Parameter(f"springs[{i}].{kind}", kind, (i,), float(getattr(model, kind)[i]), unit)
        for kind, unit in (("stiffness", "N/m"), ("free_length", "m"))
        for i in range(3)
    ]
    plan += [
        Parameter(f"{part}.anchors[{i}][{c}]", part, (i, c), float(getattr(model, part)[i, c]), "m")
        for part in ("base", "platform")
        for i in range(3)
        for c in range(2)
    ]
    for par in plan:
        p0 = par.nominal
        if par.kind in ("stiffness", "free_length"):
            scale = abs(p0)
            ends = (p0 * (0.01 if par.kind == "free_length" else 0.1), 10.0 * p0)
        else:
            scale = ell
            ends = (p0 - ell, p0 + ell)
        found: list[float | None] = []
        kinds: list[str | None] = []
        for end in ends:
            loss = stability_limit(model, q, par, end, ell, mirrors)
            kind = None if loss is None or loss.event is None else loss.event.kind
            found.append(None if loss is None else (loss.value - p0) / scale)
            kinds.append(kind)
            if loss is None:
                continue
            if nearest is None or abs(loss.value - p0) / scale < abs(nearest.relative_change):
                nearest = Fold(par.name, (loss.value - p0) / scale, loss.value - p0, kind)
        rows.append(Limit(par.name, p0, scale, found[0], found[1], kinds[0], kinds[1]))
    return Robustness(target, q.tolist(), rows, nearest)


def request_of(
    model: SpringRPRModel,
    targets,
    vary: str,
    margin: float | None,
    only: bool,
    stiffness=None,
    free_length=None,
    anchor_box=None,
) -> Request:
    """A checked request (defaults from the given model); Infeasible for targets where a spring has no length."""
    d = defaults(model)
    Q = np.atleast_2d(np.asarray(targets, float))
    if Q.shape[1] != 3 or len(Q) == 0:
        raise Infeasible("give each target pose as X,Y,PHI (m, m, rad)")
    req = Request(
        Q,
        vary,
        d["margin"] if margin is None else float(margin),
        only,
        tuple(stiffness) if stiffness else d["stiffness"],
        tuple(free_length) if free_length else d["free_length"],
        d["anchor_box"] if anchor_box is None else float(anchor_box),
    )
    l = model.lengths(Q)
    bad = np.argwhere(~(l >= MIN_LENGTH * frame_of(model).ell))
    if bad.size:
        j, i = bad[0]
        if vary == "springs":
            raise Infeasible(
                f"target {j}: spring {i + 1} would have length {l[j, i]:.3g} m (its anchors meet): "
                "no spring can hold a platform there; move the target or let the anchors vary"
            )
        raise Infeasible(
            f"target {j}: spring {i + 1} has length {l[j, i]:.3g} m there with the spec's anchors, "
            "where the search starts (the potential is not smooth at a zero-length spring); move the "
            "target, or start from other anchors in the spec"
        )
    for name, (lo, hi) in (("stiffness", req.stiffness), ("free_length", req.free_length)):
        if not 0 < lo < hi:
            raise Infeasible(f"synthesis.bounds.{name}: need 0 < low < high (got [{lo:g}, {hi:g}])")
    if not req.anchor_box > 0:
        raise Infeasible("synthesis.bounds.anchor_box: must be positive")
    if not req.margin > 0:
        raise Infeasible("synthesis.margin: must be positive (N/m)")
    for j in range(len(Q)):
        for k in range(j):
            if np.allclose(Q[j], Q[k], rtol=0, atol=1e-9):
                raise Infeasible(f"targets {k} and {j} are the same pose")
    return req


def run(model: SpringRPRModel, req: Request, accept, progress=None) -> Outcome:
    ell = frame_of(model).ell
    try:
        if req.vary == "springs":
            return synthesize_springs(model, req, ell, accept)
        return synthesize_nonlinear(model, req, ell, accept, progress)
    except np.linalg.LinAlgError as exc:  # a design the search reached where the Hessian is not finite
        raise Infeasible(
            f"the search met a design it cannot evaluate ({exc}: a spring of zero length at a "
            "target?); narrow synthesis.bounds or move the targets"
        ) from None


# --- the spec in, the spec out ------------------------------------------------------------------------


@dataclass(frozen=True)
class SynthesisResult:
    """`mechsyn synthesize`: the design (as spec text), each target against it, the design's whole equilibrium
    set, each target's robustness, and what the objective did."""

    mechanism: str
    targets: list[list[float]]
    vary: str
    margin: float
    bounds: SearchBounds
    only: bool
    status: str  # "ok", or "not met" (the closest design, with its miss)
    miss: str
    iterations: int
    result_spec: str  # YAML of the synthesised design
    achieved: list[Achieved]
    equilibria: EquilibriaResult  # of the synthesised design
    robustness: list[Robustness]
    objective: RobustSummary
    notes: list[str] = field(default_factory=list)  # changes to the platform's mass properties (platform_notes)
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians


@dataclass(frozen=True)
class RobustSummary:
    """What the robustness objective did. `status`: "improved", "kept" (no round gained), "skipped" (with
    `reason`), or "not run" (the request itself was not met). Barriers (J) and fold distances (relative
    changes, by continuation; only when the objective or a floor asks for them) are the smallest over the
    targets, at the start and at the end; a barrier is absent when no saddle bounds a target (a single
    stable state)."""

    name: str
    label: str
    unit: str
    status: str
    rounds: int = 0
    min_barrier: float | None = None
    min_tolerance: float | None = None
    start_barrier: float | None = None
    final_barrier: float | None = None
    start_tolerance: float | None = None
    final_tolerance: float | None = None
    reason: str = ""


def spec_with(spec, model: SpringRPRModel):
    """`spec` with the model's springs and anchors (three springs listed) and without `synthesis`.

    When the platform anchors moved, the platform is another plate: a given inertia is dropped, so the
    written spec takes the default rule (`mechsyn validate` shows it: a thin uniform triangular plate), and
    a given COM likewise (the centroid of the new anchors); `platform_notes` says what changed."""
    from mechsyn.schema.models import Spring

    mech = spec.mechanism
    springs = tuple(
        Spring(stiffness=float(k), free_length=float(L), damping=float(s.damping))
        for k, L, s in zip(model.stiffness, model.free_length, mech.spring_list())
    )
    anchors = tuple(tuple(float(v) for v in p) for p in model.platform)
    platform: dict[str, object] = {"anchors": anchors}
    if anchors != tuple(tuple(float(v) for v in p) for p in mech.platform.anchors):
        platform.update(inertia=None, com=None)
    new = mech.model_copy(
        update={
            "base": mech.base.model_copy(update={"anchors": tuple(tuple(float(v) for v in a) for a in model.base)}),
            "platform": mech.platform.model_copy(update=platform),
            "springs": springs,
        }
    )
    return spec.model_copy(update={"mechanism": new, "synthesis": None})


def platform_notes(spec, final) -> list[str]:
    """What the synthesised spec `final` changed of the platform's mass properties (inertia, COM)."""
    old, new = spec.mechanism.platform, final.mechanism.platform
    if tuple(map(tuple, old.anchors)) == tuple(map(tuple, new.anchors)):
        return []
    before, after = SpringRPRModel.from_spec(spec), SpringRPRModel.from_spec(final)
    notes = []
    if old.inertia is not None:
        notes.append(
            f"platform.inertia: the anchors moved, so the given {old.inertia:.6g} kg m^2 is replaced by the "
            f"default rule for the new triangle (thin uniform plate): {after.inertia:.6g} kg m^2"
        )
    if old.com is not None:
        notes.append(
            f"platform.com: the anchors moved, so the given COM is replaced by the centroid of the new "
            f"anchors ({after.com[0]:.6g}, {after.com[1]:.6g}) m"
        )
    if old.inertia is None and abs(after.inertia - before.inertia) > 0:
        notes.append(
            f"platform.inertia: the default rule gives {after.inertia:.6g} kg m^2 for the new anchors "
            f"(was {before.inertia:.6g})"
        )
    return notes


def _finite(v: float) -> float | None:
    return v if math.isfinite(v) else None


def synthesize(
    spec,
    targets=None,
    vary: str | None = None,
    margin: float | None = None,
    only: bool | None = None,
    with_robustness: bool = True,
    progress=None,
    objective: str | None = None,
    min_barrier: float | None = None,
    min_tolerance: float | None = None,
) -> SynthesisResult:
    """Springs and/or anchors of a spring-3rpr spec that make the targets stable equilibria, then robust.

    The targets are made stable equilibria (the module's theory page; under the spec's loads), then their robustness
    is raised by `objective`; the arguments override the spec's `synthesis` section.

    Parameters
    ----------
    spec : Spec
        A spring-3rpr spec.
    targets : list of [x, y, phi], optional
        Target poses (m, m, rad; default the spec's synthesis.stable).
    vary : str, optional
        "springs", "anchors" (the default) or "all".
    margin : float, optional
        The least smallest eigenvalue of S H S at each target (N/m; default 0.01 x the largest stiffness).
    only : bool, optional
        The design must have no stable equilibrium but the targets.
    with_robustness : bool
        Add the robustness table (each parameter's change to the targets' loss of stability).
    progress : callable, optional
        Called as ``progress(fraction, what)``.
    objective : str, optional
        "barrier" (the default), "tolerance" or "margin" (`mechsyn.synthesis.objectives.Objective`).
    min_barrier : float, optional
        A floor on every target's energy barrier (J).
    min_tolerance : float, optional
        A floor on every target's tolerance, the relative change of the nearest fold.

    Returns
    -------
    SynthesisResult
        Status ("ok" or "not met" and why), the synthesised spec (YAML), each target's achieved equilibrium,
        margin and barrier, the design's complete equilibrium set and the robustness table.

    Raises
    ------
    AnalysisError
        A spec of another type, no targets, or a request that cannot be met (Infeasible says why)."""
    from mechsyn.errors import require_mechanism
    from mechsyn.schema.loader import dump_spec, load_spec
    from mechsyn.schema.models import SpringRPR
    from mechsyn.statics.equilibria import equilibria
    from mechsyn.synthesis.robust import Goal, refine

    require_mechanism(spec, SpringRPR, "synthesis")
    sec = spec.synthesis
    if targets is None:
        if sec is None:
            raise AnalysisError("give target poses with --stable X,Y,PHI (or a synthesis section in the spec)")
        targets = [list(t) for t in sec.stable]
    b = sec.bounds if sec is not None else None
    model = SpringRPRModel.from_spec(spec)
    req = request_of(
        model,
        targets,
        vary or (sec.vary if sec else "anchors"),
        margin if margin is not None else (sec.margin if sec else None),
        bool(only if only is not None else (sec.only if sec else False)),
        b.stiffness if b else None,
        b.free_length if b else None,
        b.anchor_box if b else None,
    )
    loads = spec.mechanism.loads
    req = replace(req, payload_at_com=loads is None or loads.point is None)
    ell = frame_of(model).ell
    goal = Goal(
        Objective(objective or (sec.objective if sec else DEFAULT.value)),
        min_barrier if min_barrier is not None else (sec.min_barrier if sec else None),
        min_tolerance if min_tolerance is not None else (sec.min_tolerance if sec else None),
    )
    for name, v in (("min_barrier", goal.min_barrier), ("min_tolerance", goal.min_tolerance)):
        if v is not None and not (math.isfinite(v) and v > 0):
            raise Infeasible(f"synthesis.{name}: must be a positive number (got {v!r})")

    def extra_stable(m: SpringRPRModel) -> int:
        r = equilibria(spec_with(spec, m))
        return sum(1 for e in r.equilibria if e.stable and _nearest(req.targets, e.pose, ell)[1] > 1e-6 * ell)

    share = 0.4 if goal.active else 0.95
    out = run(model, req, extra_stable, None if progress is None else (lambda f, m="": progress(share * f, m)))
    summary = RobustSummary(
        goal.objective.value,
        goal.objective.label,
        goal.objective.unit,
        "not run",
        min_barrier=goal.min_barrier,
        min_tolerance=goal.min_tolerance,
    )
    if out.status == "ok" and goal.active:

        def evaluate(m: SpringRPRModel) -> list:
            """The complete set of a candidate design, which must be a valid spec (e.g. no collinear anchors)."""
            from mechsyn.errors import SpecError

            try:
                candidate = load_spec(dump_spec(spec_with(spec, m)))
            except SpecError as exc:
                raise InvalidDesign(str(exc)) from None
            return equilibria(candidate).equilibria

        refined = refine(
            model,
            req,
            out.model,
            goal,
            ell,
            evaluate,
            None if progress is None else (lambda f, m="": progress(0.4 + 0.55 * f, m)),
        )
        out = replace(out, model=refined.model, iterations=out.iterations + refined.iterations)
        summary = replace(
            summary,
            status=refined.status,
            rounds=refined.rounds,
            reason=refined.reason,
            start_barrier=_finite(refined.start.barrier),
            final_barrier=_finite(refined.final.barrier),
            start_tolerance=_finite(refined.start.tolerance) if refined.final.folds else None,
            final_tolerance=_finite(refined.final.tolerance) if refined.final.folds else None,
        )
    elif out.status == "ok":
        summary = replace(summary, status="skipped", reason="the margin objective asks for nothing beyond the targets")
    if progress is not None:
        progress(0.95, "verifying the design (complete set, barriers, robustness)")
    from mechsyn.errors import SpecError

    try:
        final = load_spec(dump_spec(spec_with(spec, out.model)))  # exactly what synthesized.yaml will hold
    except SpecError as exc:
        raise Infeasible(
            f"the design found is not a valid spec ({exc}); narrow synthesis.bounds or move the targets"
        ) from None
    result = equilibria(final, barriers=True)
    fm = SpringRPRModel.from_spec(final)
    lowest = {c.from_: c for c in (result.landscape.lowest if result.landscape else [])}
    achieved = []
    for j, q in enumerate(req.targets):
        stable = [e for e in result.equilibria if e.stable]
        if stable:
            e, dist = min(((e, _nearest(q[None], e.pose, ell)[1]) for e in stable), key=lambda t: t[1])
            pose, ident = e.pose.array.tolist(), e.id
        else:
            pose, dist, ident = None, math.inf, None
        # the target's id (its place among the requested targets, from 0) and the design's nearest stable
        # equilibrium by its id in `equilibria`
        low = lowest.get(ident) if ident is not None else None
        achieved.append(
            Achieved(
                j,
                q.tolist(),
                ident,
                pose,
                dist,
                float(margins(fm, q[None], ell)[0]),
                low.barrier if low is not None else None,
                low.to if low is not None else None,
            )
        )
    status = out.status
    miss = out.miss
    if any(a.distance > 1e-9 * max(1.0, ell) for a in achieved) and status == "ok":
        status, miss = "not met", "a target is not among the synthesised design's stable equilibria to round-off"
    rob = (
        [robustness(fm, np.array(a.pose), ell, a.target) for a in achieved if a.pose is not None]
        if with_robustness
        else []
    )
    notes = platform_notes(spec, final) + fragility_notes(achieved, rob, fm, ell)
    short = floors_missed(goal, achieved, rob, len([e for e in result.equilibria if e.stable]))
    if short and status == "ok":
        status, miss = "not met", "; ".join(short)
    return SynthesisResult(
        mechanism=spec.name,
        targets=req.targets.tolist(),
        vary=req.vary,
        margin=req.margin,
        bounds=SearchBounds(list(req.stiffness), list(req.free_length), req.anchor_box),
        only=req.only,
        status=status,
        miss=miss,
        iterations=out.iterations,
        result_spec=dump_spec(final),
        achieved=achieved,
        equilibria=result,
        robustness=rob,
        objective=summary,
        notes=notes,
    )


def floors_missed(goal: Goal, achieved: list[Achieved], robustness: list[Robustness], stable: int) -> list[str]:
    """The floors of `goal` the design misses, measured as reported: each target's barrier from the
    landscape (none counts as missed unless the target is the only stable state) and its nearest fold
    from the continuation."""
    out = []
    if goal.min_barrier is not None:
        for a in achieved:
            b = a.barrier
            if (b is None and stable > 1) or (b is not None and b < goal.min_barrier):
                have = "no saddle found above it" if b is None else f"{b:.4g} J"
                out.append(f"target {a.target}: barrier {have}, below --min-barrier {goal.min_barrier:g} J")
    if goal.min_tolerance is not None:
        for r in robustness:
            near = r.nearest
            if near is not None and abs(near.relative_change) < goal.min_tolerance:
                out.append(
                    f"target {r.target}: a fold at a {near.relative_change:+.4g} relative change of "
                    f"{near.parameter}, nearer than --min-tolerance {goal.min_tolerance:g}"
                )
    return out


SMALL_BARRIER = 1e-3  # a target's barrier below this x k_max ell^2 (J) is warned about
SMALL_FOLD = 0.01  # a target's nearest fold closer than this relative change of one parameter is warned about


def fragility_notes(
    achieved: list[Achieved], robustness: list[Robustness], model: SpringRPRModel, ell: float
) -> list[str]:
    """Warnings for targets that a small disturbance or a small manufacturing error snaps away: a barrier below
    SMALL_BARRIER k_max ell^2, or a fold within SMALL_FOLD of one spring parameter."""
    scale = SMALL_BARRIER * float(np.max(model.stiffness)) * ell**2
    out = []
    for a in achieved:
        if a.barrier is not None and a.barrier < scale:
            out.append(
                f"target {a.target}: its energy barrier is {a.barrier:.3g} J, below {SMALL_BARRIER:g} "
                f"k_max l^2 = {scale:.3g} J: a small disturbance switches it to equilibrium {a.barrier_to}"
            )
    for r in robustness:
        near = r.nearest
        if near is not None and abs(near.relative_change) < SMALL_FOLD:
            rel = f"{100 * near.relative_change:+.3g} %"
            change = (
                f"a {near.change:+.3g} m shift of {near.parameter} ({rel} of the frame length)"
                if "anchors" in near.parameter
                else f"a {rel} change of {near.parameter}"
            )
            out.append(
                f"target {r.target}: it stops being stable at {change} (below {100 * SMALL_FOLD:g} %): within "
                "a manufacturing tolerance"
            )
    return out


def _nearest(Q: np.ndarray, pose: Pose, ell: float) -> tuple[int, float]:
    q = pose.array
    d = [
        math.sqrt((q[0] - t[0]) ** 2 + (q[1] - t[1]) ** 2 + (ell * math.remainder(q[2] - t[2], 2 * math.pi)) ** 2)
        for t in np.atleast_2d(Q)
    ]
    j = int(np.argmin(d))
    return j, float(d[j])
