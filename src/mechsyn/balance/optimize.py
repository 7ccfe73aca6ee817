"""The cheapest reactionless design: the free parameters (m4, a1, a2 and, with counter-rotations, the gear
ratio k) searched within bounds for the least added mass, added inertia or peak actuator torque, or the
Pareto front over all three (`mechsyn.balance.cost` defines them).
Theory: [theory/balancing.md](../../../docs/theory/balancing.md#the-cheapest-design).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Callable, Optional

import numpy as np

from mechsyn.balance.cost import BalancingCost, StaticCost, cost, original_parameters, static_cost
from mechsyn.balance.counterrotation import BalanceSettings, rotors_for, trajectory_of, verify
from mechsyn.balance.design import Infeasible, arm_and_mass, bar_with_end_mass, design_leg, leg_terms
from mechsyn.balance.torques import TorqueBasis, torque_basis
from mechsyn.errors import AnalysisError, require_mechanism
from mechsyn.limits import MASS_RANGE
from mechsyn.kinematics import leg_motion
from mechsyn.model.three_rrr import ThreeRRRModel
from mechsyn.balance.objectives import SINGLE
from mechsyn.balance.optimization import FrontDesign, Optimization, SpecDesign
from mechsyn.schema.models import Balance, CounterRotation, Optimize, ParallelogramDesign, Spec, ThreeRRR

if TYPE_CHECKING:
    from mechsyn.balance.counterrotation import CounterRotationResult
    from mechsyn.balance.trajectory import TrajectoryResult

Progress = Optional[Callable[..., None]]
OBJECTIVES = {o.value: o.cost.key for o in SINGLE if o.cost is not None}  # objective -> its cost key
DEFAULT_A = (2.0, 20.0)
DEFAULT_GEAR = (-10.0, -1.0)
DEFAULT_M4 = (0.1, 10.0)  # times the mean mass of the original links
PARETO_SAMPLES = 4096  # Sobol points of the box (a power of two)
SEED = 20261215
OPTIMIZER = {
    **{
        name: "scipy.optimize.differential_evolution (seeded, Sobol initialisation, trust-constr polish) under the "
        "arm constraint"
        for name in OBJECTIVES
    },
    "pareto": f"non-dominated set of a scrambled Sobol sample ({PARETO_SAMPLES} designs, seeded) plus the "
    "differential-evolution optimum of each objective, each member then polished by local searches "
    "(SLSQP on min t: every objective <= t times the member's) until none dominates it by more than 0.1 %",
}
SHAKING_LIMIT = 1e-9  # every returned design is verified to this balanced/original shaking ratio
AT_BOUND = 1e-6  # a parameter within this fraction of its range from a bound is reported on that bound

# differential evolution's settings shared by every search here: seeded, a relative tolerance only, Sobol
# starts, the population evaluated in one vectorised call, then polished
EVOLUTION: dict = {"seed": SEED, "atol": 0, "polish": True, "init": "sobol", "vectorized": True, "updating": "deferred"}


@dataclass(frozen=True)
class Problem:
    """The search: parameter names, bounds and the evaluation context."""

    method: str
    objective: str
    names: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    max_arm_ratio: float
    model: ThreeRRRModel
    basis: TorqueBasis | None
    reference: tuple[np.ndarray, np.ndarray] | None
    spec_gear_ratio: float = -1.0
    motion: tuple | None = None  # (trajectory, leg motion) of the verification: the same for every design


def problem(spec: Spec, method: str, objective: str | None = None) -> Problem:
    """The optimisation problem of a 3rrr spec (`balance.optimize`, or the defaults) for `method`."""
    require_mechanism(spec, ThreeRRR, "balancing")
    bal = spec.balance or Balance()
    opt = bal.optimize or Optimize()
    objective = objective or opt.objective
    if method == "trajectory" and objective in ("torque", "pareto"):
        raise AnalysisError(
            f"balance.optimize.objective: {objective} needs --method counterrotation (the trajectory "
            "method replans the motion for every design; it optimises mass or inertia)"
        )
    model = ThreeRRRModel.from_spec(spec)
    mean_link = float(np.mean(np.concatenate([model.m1, model.m2])))
    b = opt.bounds
    # the default m4 range, kept within the supported masses (a chosen design must be a valid spec)
    default_m4 = (max(MASS_RANGE[0], DEFAULT_M4[0] * mean_link), min(MASS_RANGE[1], DEFAULT_M4[1] * mean_link))
    bounds = {
        "m4": tuple(b.m4) if b.m4 else default_m4,
        "a1": tuple(b.a1) if b.a1 else DEFAULT_A,
        "a2": tuple(b.a2) if b.a2 else DEFAULT_A,
    }
    names: tuple[str, ...] = ("m4", "a1", "a2")
    if method == "counterrotation":
        bounds["gear_ratio"] = tuple(b.gear_ratio) if b.gear_ratio else DEFAULT_GEAR
        names += ("gear_ratio",)
    basis = reference = None
    settings = BalanceSettings.of(spec)
    traj = trajectory_of(model, settings, 401)  # AnalysisError when balance.trajectory is missing
    motion = leg_motion(model, traj)
    if method == "counterrotation":
        basis = torque_basis(model, traj, motion)
        P0 = original_parameters(model)
        reference = (basis.torques(P0), basis.kinetic_energy(P0))
    return Problem(
        method,
        objective,
        names,
        {k: (float(v[0]), float(v[1])) for k, v in bounds.items()},
        opt.max_arm_ratio,
        model,
        basis,
        reference,
        settings.gear_ratio,
        (traj, motion),
    )


def evaluate(pb: Problem, x: np.ndarray) -> BalancingCost | StaticCost | None:
    """The full cost of the design with parameters x (in `pb.names` order) from its explicit bodies
    (`mechsyn.balance.cost`); None when it is infeasible."""
    p = parameters(pb, x)
    try:
        legs = [design_leg(pb.model, i, p["m4"], p["a1"], p["a2"]) for i in range(3)]
        rotors = [rotors_for(leg, p["gear_ratio"]) for leg in legs] if "gear_ratio" in p else [[], [], []]
    except Infeasible:
        return None
    if pb.basis is None:
        return static_cost(pb.model, legs, rotors)
    return cost(pb.model, legs, rotors, pb.basis, pb.reference)[0]


def parameters(pb: Problem, x) -> dict[str, float]:
    return dict(zip(pb.names, (float(v) for v in x)))


def batch(pb: Problem, X: np.ndarray) -> dict[str, np.ndarray]:
    """The search objectives of many designs at once, X (S, len(names)): added_mass, added_inertia,
    peak_torque (with a torque basis), arm_ratio; NaN where a design is infeasible.

    The same closed forms as `design_leg` + `mechsyn.balance.cost`, restated over arrays for the
    optimiser (the tests check the two agree): per leg the physical parameters (P11, P22, P12) of
    `mechsyn.balance.torques`, with the rotors I_a = -(A - D)/k, I_b = -D/k adding -k (A - D) and -k D."""
    X = np.atleast_2d(np.asarray(X, float))
    m4, a1, a2 = X[:, 0], X[:, 1], X[:, 2]
    k = X[:, 3] if X.shape[1] > 3 else None
    S = len(X)
    mass, inertia, arm = np.zeros(S), np.zeros(S), np.zeros(S)
    P = np.zeros((S, 3, 3))
    with np.errstate(invalid="ignore", divide="ignore"):
        for i in range(3):
            t = leg_terms(pb.model, i)
            d1, m1 = arm_and_mass(t, m4, a1, a2)
            L1, L4 = d1 + t.lp, d1 + t.d2
            al1, be4 = L1 / a1 - d1, L4 / a2 - d1
            I_1 = bar_with_end_mass(m1, L1, a1)[2]
            I_4 = bar_with_end_mass(m4, L4, a2)[2]
            P11 = t.m3 * t.c3**2 + t.I3 + t.md * t.lp**2 + m1 * al1**2 + I_1
            P22 = t.md * t.cd**2 + t.Id + m1 * t.d2**2 + m4 * be4**2 + I_4
            P12 = t.md * t.lp * t.cd + m1 * al1 * t.d2
            links = I_1 + m1 * al1**2 + I_4 + m4 * be4**2
            if k is not None:  # A - D and D include the platform share at the tip
                A_D, D = P11 + t.share * t.lp**2, P22 + t.share * t.ld**2
                P11, P22 = P11 - k * A_D, P22 - k * D
                links = links - k * (A_D + D)  # the rotors I_a + I_b = -(A - D + D) / k, reflected: x k^2
            P[:, i] = np.column_stack([P11, P22, P12])
            mass += m1 + m4
            inertia += links
            arm = np.maximum(arm, np.maximum(L1, L4) / max(t.lp, t.ld))
    out = {"added_mass": mass, "added_inertia": inertia, "arm_ratio": np.where(np.isfinite(mass), arm, np.nan)}
    if pb.basis is not None:
        peak = np.full(S, np.nan)
        ok = np.isfinite(mass)
        for lo in range(0, S, 256):  # chunks keep the (S, N, 3) torques small
            sel = np.flatnonzero(ok[lo : lo + 256]) + lo
            if sel.size:
                tau = pb.basis.platform[None] + np.einsum("naik,sik->sna", pb.basis.legs, P[sel])
                peak[sel] = np.max(np.abs(tau), axis=(1, 2))
        out["peak_torque"] = peak
    return out


def _scaled(pb: Problem, u: np.ndarray) -> np.ndarray:
    lo = np.array([pb.bounds[n][0] for n in pb.names])
    hi = np.array([pb.bounds[n][1] for n in pb.names])
    return lo + u * (hi - lo)


BIG = 1e300  # an infeasible design's value for the searches (NaN cannot be minimised)


def _vectorised(
    pb: Problem, key: str, count: list[int], fixed: float | None = None, constraint: bool = False
) -> Callable[[np.ndarray], np.ndarray | float]:
    """The figure `key` of `batch` as differential evolution calls it: xT (dims,) for one design or (dims, S) for
    S (a constraint's values then (1, S)), the gear ratio `fixed` when it is not searched, infeasible designs at
    BIG; every design evaluated is counted in count[0]."""

    def f(xT: np.ndarray) -> np.ndarray | float:
        X = np.atleast_2d(np.asarray(xT, float).T) if np.ndim(xT) > 1 else np.asarray(xT, float)[None]
        if fixed is not None:
            X = np.column_stack([X, np.full(len(X), fixed)])
        count[0] += len(X)
        v = batch(pb, X)[key]
        v = np.where(np.isfinite(v), v, BIG)
        if np.ndim(xT) > 1:
            return v[None] if constraint else v
        return float(v[0])

    return f


def _single(pb: Problem, key: str) -> tuple[np.ndarray | None, int]:
    """Differential evolution on one objective under the arm constraint; (best x or None, evaluations).

    The added mass does not depend on the gear ratio: it is searched over (m4, a1, a2) with the spec's
    gear ratio (default -1) clipped to its bounds."""
    from scipy.optimize import NonlinearConstraint, differential_evolution

    dims = searched(pb, key)
    fixed = _fixed_gear(pb) if len(dims) < len(pb.names) else None
    count = [0]
    f = _vectorised(pb, key, count, fixed)
    arm = _vectorised(pb, "arm_ratio", count, fixed, constraint=True)

    with warnings.catch_warnings():  # trust-constr's polish reports flat or singular steps; the result is checked below
        warnings.simplefilter("ignore")
        res = differential_evolution(
            f,
            [pb.bounds[n] for n in dims],
            tol=1e-9,
            maxiter=1000,
            popsize=20,
            **EVOLUTION,
            constraints=NonlinearConstraint(arm, -np.inf, pb.max_arm_ratio),
        )
    x = np.append(res.x, fixed) if fixed is not None else res.x
    c = batch(pb, x[None])
    ok = bool(np.isfinite(c[key][0])) and c["arm_ratio"][0] <= pb.max_arm_ratio * (1 + 1e-12)
    return (x if ok else None), count[0]


def searched(pb: Problem, key: str | None = None) -> list[str]:
    """The parameters the search varies for the cost `key` (default: the problem's objective's): all of them but
    the gear ratio for the added mass, which does not depend on it."""
    key = OBJECTIVES.get(pb.objective) if key is None else key
    return [n for n in pb.names if not (key == "added_mass" and n == "gear_ratio")]


def _fixed_gear(pb: Problem) -> float:
    lo, hi = pb.bounds["gear_ratio"]
    return float(min(max(pb.spec_gear_ratio, lo), hi))


def nondominated(points: np.ndarray) -> np.ndarray:
    """Indices of the rows of `points` (n, m) not dominated by any other (minimisation), in input order."""
    keep = []
    for i, p in enumerate(points):
        dominated = np.any(np.all(points <= p, axis=1) & np.any(points < p, axis=1))
        if not dominated:
            keep.append(i)
    return np.array(keep, int)


def _least_arm(pb: Problem) -> tuple[float, np.ndarray | None, int]:
    """The shortest counterweight arm over the whole box (differential evolution, unconstrained: a smooth and
    cheap objective); (arm ratio, where, evaluations). Above max_arm_ratio, no design is feasible: the search
    stops before it starts."""
    from scipy.optimize import differential_evolution

    count = [0]
    arm = _vectorised(pb, "arm_ratio", count)

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = differential_evolution(
            arm,
            [pb.bounds[n] for n in pb.names],
            tol=1e-10,
            maxiter=200,
            popsize=10,
            **EVOLUTION,
        )
    value = float(res.fun)
    return (value, np.asarray(res.x, float), count[0]) if value < BIG else (math.inf, None, count[0])


def search(pb: Problem, progress: Progress = None) -> tuple[list[np.ndarray], int]:
    """(designs: the optimum, or the Pareto front sorted by added mass; evaluations)."""
    progress = progress or (lambda fraction, what=None: None)
    least, where, n_arm = _least_arm(pb)
    if not least <= pb.max_arm_ratio:
        raise _no_design(pb, None if where is None else (least, where))
    if pb.objective != "pareto":
        progress(0.0, f"minimising {pb.objective}")
        x, n = _single(pb, OBJECTIVES[pb.objective])
        if x is None:
            raise _no_design(pb)
        return [x], n + n_arm
    from scipy.stats import qmc

    u = qmc.Sobol(len(pb.names), scramble=True, seed=SEED).random(PARETO_SAMPLES)
    xs = list(_scaled(pb, u))
    evaluations = len(xs) + n_arm
    for j, (name, key) in enumerate(OBJECTIVES.items()):
        progress(0.15 * j, f"front: minimising {name}")
        x, n = _single(pb, key)
        evaluations += n
        if x is not None:
            xs.append(x)
    X = np.array(xs)
    c = batch(pb, X)
    pts = np.column_stack([c[k] for k in OBJECTIVES.values()])
    ok = np.all(np.isfinite(pts), axis=1) & (c["arm_ratio"] <= pb.max_arm_ratio)
    if not ok.any():
        raise _no_design(pb)
    X, pts = X[ok], pts[ok]
    front = nondominated(pts)
    progress(0.45, f"polishing a front of {len(front)}")
    polished, n = _polish_front(pb, X[front])
    evaluations += n
    X = np.vstack([X[front], polished])
    c = batch(pb, X)
    pts = np.column_stack([c[k] for k in OBJECTIVES.values()])
    front = nondominated(pts)
    _, first = np.unique(np.round(pts[front], 12), axis=0, return_index=True)  # a member polished onto another
    front = front[np.sort(first)]
    order = front[np.lexsort(pts[front].T[::-1])]
    return [X[i] for i in order], evaluations


POLISH_MARGIN = 1e-3  # a front member is replaced when a local search dominates it by more (all objectives)


def _dominating_step(pb: Problem, x0: np.ndarray) -> tuple[np.ndarray, float, int]:
    """A local search from x0 for a design that dominates it: min t s.t. f_j(x) <= t f_j(x0) for the three
    objectives, the arm constraint and the bounds (SLSQP on the epigraph, the box scaled to [0, 1]).
    (x, t, evaluations): t < 1 means x is better than x0 in every objective by the factor t."""
    from scipy.optimize import minimize

    lo = np.array([pb.bounds[n][0] for n in pb.names])
    hi = np.array([pb.bounds[n][1] for n in pb.names])
    keys = list(OBJECTIVES.values())
    f0 = np.array([batch(pb, x0[None])[k][0] for k in keys])
    count = [0]
    big = 1e6

    def values(z):
        count[0] += 1
        c = batch(pb, (lo + np.clip(z[:-1], 0, 1) * (hi - lo))[None])
        f = np.array([c[k][0] for k in keys]) / f0
        arm = c["arm_ratio"][0]
        return np.where(np.isfinite(f), f, big), (arm if np.isfinite(arm) else big)

    cons = [
        {"type": "ineq", "fun": lambda z: z[-1] - values(z)[0]},
        {"type": "ineq", "fun": lambda z: pb.max_arm_ratio - values(z)[1]},
    ]
    z0 = np.append((x0 - lo) / (hi - lo), 1.0)
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        res = minimize(
            lambda z: z[-1],
            z0,
            jac=lambda z: np.eye(len(z))[-1],
            method="SLSQP",
            constraints=cons,
            bounds=[(0.0, 1.0)] * (len(z0) - 1) + [(0.0, 2.0)],
            options={"maxiter": 100, "ftol": 1e-12},
        )
    x = lo + np.clip(res.x[:-1], 0, 1) * (hi - lo)
    f, arm = values(np.append((x - lo) / (hi - lo), 0.0))
    t = float(np.max(f)) if arm <= pb.max_arm_ratio * (1 + 1e-12) else math.inf
    return x, t, count[0]


def _polish_front(pb: Problem, X: np.ndarray) -> tuple[np.ndarray, int]:
    """Each front member moved, by repeated local searches (`_dominating_step`), until none dominates it by
    more than POLISH_MARGIN: a sample's non-dominated set is non-dominated only within the sample."""
    out, evaluations = [], 0
    for x in X:
        for _ in range(20):
            y, t, n = _dominating_step(pb, x)
            evaluations += n
            if not t < 1.0 - POLISH_MARGIN:
                break
            x = y
        out.append(x)
    return np.array(out), evaluations


def _no_design(pb: Problem, least: tuple[float, np.ndarray] | None = None) -> AnalysisError:
    """Which bound makes the box infeasible: the shortest arm reachable (`least`: its ratio and where, else from a
    Sobol sample of the box), or no positive design at all."""
    from scipy.stats import qmc

    box = ", ".join(f"{n} in [{pb.bounds[n][0]:g}, {pb.bounds[n][1]:g}]" for n in pb.names)
    if least is None:
        xs = _scaled(pb, qmc.Sobol(len(pb.names), scramble=True, seed=SEED).random(4096))
        arms = batch(pb, xs)["arm_ratio"]
        if not np.isfinite(arms).any():
            return AnalysisError(
                f"balance.optimize.bounds: no design with {box} balances the legs (every one needs "
                "a negative mass or length); widen the bounds"
            )
        j = int(np.nanargmin(arms))
        least = float(arms[j]), xs[j]
    best, x = least
    at = ", ".join(f"{n} = {v:.4g}" for n, v in zip(pb.names, x))
    return AnalysisError(
        f"balance.optimize.max_arm_ratio: no design with {box} keeps the counterweight links within "
        f"{pb.max_arm_ratio:g} times the leg's longest link (the shortest found: {best:.3g} times, at "
        f"{at}); raise max_arm_ratio or the upper bound of m4"
    )


def chosen_index(pb: Problem, costs: list[BalancingCost | StaticCost]) -> int:
    """The front member nearest the ideal point, objectives scaled to [0, 1] over the front."""
    if len(costs) == 1:
        return 0
    pts = np.array([[c.value(k) for k in OBJECTIVES.values()] for c in costs])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return int(np.argmin(np.linalg.norm((pts - lo) / span, axis=1)))


def with_parameters(spec: Spec, params: dict[str, float]) -> Spec:
    """The spec with these free parameters and without `balance.optimize`: `balance` reproduces the design."""
    bal = spec.balance or Balance()
    new = bal.model_copy(
        update={
            "parallelogram": ParallelogramDesign(m4=params["m4"], a1=params["a1"], a2=params["a2"]),
            "counterrotation": (
                CounterRotation(gear_ratio=params["gear_ratio"]) if "gear_ratio" in params else bal.counterrotation
            ),
            "optimize": None,
        }
    )
    return spec.model_copy(update={"balance": new})


def optimize(
    spec: Spec, method: str = "counterrotation", objective: str | None = None, progress: Progress = None
) -> tuple[Spec, Optimization]:
    """Optimise the balancing design of a 3rrr spec for an objective, every candidate verified.

    Parameters
    ----------
    spec : Spec
        A 3rrr spec with its balance section (and balance.optimize's bounds).
    method : str
        "counterrotation" or "trajectory".
    objective : str, optional
        What to minimise: a cost key (e.g. "mass", "inertia", "torque") or "pareto" (default the spec's).
    progress : callable, optional
        Called as ``progress(fraction, what)`` as the search and the verification advance.

    Returns
    -------
    (Spec, Optimization)
        The chosen design's spec, and how it was chosen: objective, bounds, evaluations, the front with each
        design's parameters, cost and verified shaking ratio, the chosen one, and the spec's own design.

    Raises
    ------
    AnalysisError
        A spec of another type, an unknown method or objective, or bounds no design meets."""
    pb = problem(spec, method, objective)
    progress = progress or (lambda fraction, what=None: None)
    xs, evaluations = search(pb, lambda f, what=None: progress(0.6 * f, what))
    front: list[FrontDesign] = []
    for j, x in enumerate(xs):
        progress(0.5 + 0.5 * j / len(xs), f"verifying design {j + 1} of {len(xs)}")
        params = parameters(pb, x)
        c = evaluate(pb, x)
        ratio = _verified_ratio(pb, spec, params)
        if not ratio <= SHAKING_LIMIT:  # pragma: no cover - guards the construction
            raise AnalysisError(f"design {params} fails the shaking verification (ratio {ratio:.3e})")
        assert c is not None  # a design inside the bounds has a cost
        front.append(
            FrontDesign(
                parameters=params,
                at_bound=at_bound(pb, params),
                cost=c.totals if isinstance(c, BalancingCost) else c,
                shaking_ratio=ratio,
            )
        )
    k = chosen_index(pb, [d.cost for d in front])
    block = Optimization(
        objective=pb.objective,
        method=method,
        optimizer=OPTIMIZER[pb.objective],
        bounds={n: pb.bounds[n] for n in pb.names},
        max_arm_ratio=pb.max_arm_ratio,
        evaluations=evaluations,
        front=front,
        chosen=front[k],
        chosen_index=k,
        default=_default(pb, spec),
        warnings=bound_warnings(pb, front[k]),
    )
    return with_parameters(spec, front[k].parameters), block


def at_bound(pb: Problem, params: dict[str, float]) -> dict[str, str]:
    """{parameter: "lower" | "upper"} for the searched parameters within AT_BOUND of their range from a bound."""
    out = {}
    for n in searched(pb):
        v = params[n]
        lo, hi = pb.bounds[n]
        tol = AT_BOUND * (hi - lo)
        if v - lo <= tol:
            out[n] = "lower"
        elif hi - v <= tol:
            out[n] = "upper"
    return out


def bound_warnings(pb: Problem, design: FrontDesign) -> list[str]:
    """A warning for each parameter of the chosen design that sits on a bound: the optimum may lie beyond it."""
    out = []
    for n, side in design.at_bound.items():
        bound = pb.bounds[n][0 if side == "lower" else 1]
        out.append(
            f"the chosen design's {n} = {design.parameters[n]:.6g} sits on its {side} bound ({bound:g}): the "
            f"best design may lie beyond it; widen balance.optimize.bounds.{n} to see"
        )
    return out


@dataclass(frozen=True)
class Optimized:
    """The optimised design: its result (designed and verified as `mechsyn balance` does, with its
    `optimization`) and its spec as YAML text (no balance.optimize section)."""

    result: CounterRotationResult | TrajectoryResult
    spec: str


def optimized(
    spec: Spec,
    method: str = "counterrotation",
    objective: str | None = None,
    samples: int = 401,
    progress: Progress = None,
) -> Optimized:
    """Optimise, then design and verify the chosen parameters exactly as `mechsyn balance` does."""
    from mechsyn.balance.counterrotation import counterrotation
    from mechsyn.balance.design import require_replaceable
    from mechsyn.balance.trajectory import plan
    from mechsyn.schema.loader import dump_spec

    require_replaceable(ThreeRRRModel.from_spec(spec), method)  # before any search
    chosen, block = optimize(spec, method, objective, progress)
    result = counterrotation(chosen, samples=samples) if method == "counterrotation" else plan(chosen, samples=samples)
    return Optimized(result=replace(result, optimization=block), spec=dump_spec(chosen))


def _verified_ratio(pb: Problem, spec: Spec, params: dict[str, float]) -> float:
    """Shaking ratio balanced/original along the verification motion, from explicit bodies."""
    legs = [design_leg(pb.model, i, params["m4"], params["a1"], params["a2"]) for i in range(3)]
    assert pb.motion is not None  # set with the problem
    traj, motion = pb.motion
    if pb.method == "counterrotation":
        rotors = [rotors_for(leg, params["gear_ratio"]) for leg in legs]
        return verify(pb.model, legs, rotors, traj, motion)[0].ratio
    # trajectory method: the COM condition is what the design guarantees along any motion (the moment
    # needs the planned phi, verified when the chosen design is planned)
    return verify(pb.model, legs, [[], [], []], traj, motion)[0].force_ratio


def _default(pb: Problem, spec: Spec) -> SpecDesign | None:
    """The spec's own design (its balance.parallelogram and gear ratio), for comparison; None without one."""
    bal = spec.balance
    if bal is None or bal.parallelogram is None:
        return None
    p = bal.parallelogram
    params = {"m4": p.m4, "a1": p.a1, "a2": p.a2}
    if "gear_ratio" in pb.names:
        params["gear_ratio"] = bal.counterrotation.gear_ratio if bal.counterrotation else -1.0
    c = evaluate(pb, np.array([params[n] for n in pb.names]))
    if c is None:
        return None
    breaks = [
        f"{n} = {params[n]:.4g} outside [{pb.bounds[n][0]:.4g}, {pb.bounds[n][1]:.4g}]"
        for n in pb.names
        if not pb.bounds[n][0] <= params[n] <= pb.bounds[n][1]
    ]
    if c.arm_ratio > pb.max_arm_ratio:
        breaks.append(f"arm ratio {c.arm_ratio:.3g} above max_arm_ratio {pb.max_arm_ratio:g}")
    return SpecDesign(parameters=params, cost=c, breaks=breaks)
