"""Equilibrium branches of the spring 3-RPR under one parameter, by pseudo-arclength continuation, with
their folds (LP) and branch points (BP).
Theory: [theory/branches.md](../../../docs/theory/branches.md#pseudo-arclength-continuation).
"""

from __future__ import annotations


import math
import re
from dataclasses import dataclass, field, replace

import numpy as np

from mechsyn.errors import AnalysisError
from mechsyn.model.geometry import Pose
from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.model.summary import SpringRPRSummary, model_summary
from mechsyn.statics import symmetry
from mechsyn.statics.continuation import ARCLENGTH, Branch, End, Event, Parameter, Point, Scaled, Stop, Varied
from mechsyn.statics.continuation import classified, double_zero
from mechsyn import _core
from mechsyn.statics.energy import derivatives, equilibrium_near, packed
from mechsyn.statics.verify import distinct
from mechsyn.statics.normalize import frame_of
from mechsyn.statics.payload import Capacity
from mechsyn.dynamics.switching import Edge, SwitchingSetup, SwitchRow
from mechsyn.statics.equilibria import EquilibriaResult, SearchSettings
from mechsyn.schema.models import Spec, SpringRPR

MAX_TOTAL_POINTS = 40_000  # over all branches: past it no further branch is started (the result says so)
STALLED = 1e-9  # a corrector step below this and no smaller than half the one before: at the noise floor
COLLAPSE = 1e-4  # frame lengths: a spring this short ends a branch (V is not smooth there)


# --- the parameter ------------------------------------------------------------------------------


_FIELD = re.compile(
    r"(?:mechanism\.)?(springs(?:\[(\d)\])?\.(stiffness|free_length)|(base|platform)\.anchors\[(\d)\]\[(\d)\]"
    r"|loads\.((force|gravity)\[(\d)\]|moment))$"
)


def parameter_of(spec: Spec | None, model: SpringRPRModel, actuator: str | None, field_path: str | None) -> Parameter:
    """The continuation parameter of `branches`, read at the edge from the spec.

    Parameters
    ----------
    spec : Spec or None
        The spring-3rpr spec whose field `field_path` names; None for a torque.
    model : SpringRPRModel
        The spec's model (`SpringRPRModel.from_spec`): the parameter's nominal value is read from it.
    actuator : str or None
        "A1", "A2" or "A3": a constant torque at that base joint (N m, counter-clockwise on the leg, nominal 0).
    field_path : str or None
        A spec field path (see `branches`); exactly one of `actuator` and `field_path`.

    Returns
    -------
    Parameter
        Its name, kind, the legs, anchor coordinate or load component it sets, nominal value and unit (N m, N/m,
        m, N or m/s^2).

    Raises
    ------
    AnalysisError
        An unknown actuator or field path, a spring named that the spec does not list, or a field path without
        its spec."""
    if field_path is None:
        m = re.fullmatch(r"A([123])", actuator or "")
        if not m:
            raise AnalysisError(f"--actuator {actuator}: one of A1, A2, A3 (the base joints)")
        i = int(m.group(1)) - 1
        return Parameter(f"torque A{i + 1}", "torque", (i,), 0.0, "N m")
    m = _FIELD.fullmatch(field_path)
    if not m:
        raise AnalysisError(
            f"--parameter {field_path}: not a value the equilibria depend on; use "
            "mechanism.springs.stiffness / .free_length (all springs, or springs[i] when the spec "
            "lists them), mechanism.base.anchors[i][c], mechanism.platform.anchors[i][c], "
            "mechanism.loads.force[c], .gravity[c] or .moment"
        )
    if spec is None or not isinstance(spec.mechanism, SpringRPR):
        raise AnalysisError(f"--parameter {field_path}: a field path of a spring-3rpr spec, which is needed")
    mech = spec.mechanism
    if m.group(7):
        return _load_parameter(field_path, mech, model, m.group(8), m.group(9))
    if m.group(3):
        kind = m.group(3)
        listed = isinstance(mech.springs, tuple)
        if m.group(2) is not None:
            if not listed:
                raise AnalysisError(
                    f"--parameter {field_path}: the spec has one spring mapping for all legs; use "
                    f"mechanism.springs.{kind}"
                )
            legs: tuple[int, ...] = (int(m.group(2)),)
            if legs[0] > 2:
                raise AnalysisError(f"--parameter {field_path}: springs are springs[0] to springs[2]")
        else:
            if listed:
                raise AnalysisError(
                    f"--parameter {field_path}: the spec lists three springs; name one, e.g. "
                    f"mechanism.springs[0].{kind}"
                )
            legs = (0, 1, 2)
        value = float(getattr(model, kind)[legs[0]])
        return Parameter(field_path, kind, legs, value, "N/m" if kind == "stiffness" else "m")
    kind, a, c = m.group(4), int(m.group(5)), int(m.group(6))
    if a > 2 or c > 1:
        raise AnalysisError(f"--parameter {field_path}: anchors are [0..2][0..1]")
    arr = model.base if kind == "base" else model.platform
    return Parameter(field_path, kind, (a, c), float(arr[a, c]), "m")


def _load_parameter(
    field_path: str, mech, model: SpringRPRModel, which: str | None, component: str | None
) -> Parameter:
    """A load parameter: a component of the force at the spec's load point (default the COM), of gravity (m/s^2,
    the weight at the COM), or the moment."""
    if component is None:
        return Parameter(field_path, "load", (2,), float(model.moment), "N m")
    c = int(component)
    if c > 1:
        raise AnalysisError(f"--parameter {field_path}: {which} has components {which}[0] (x) and {which}[1] (y)")
    loads = mech.loads
    com = (float(model.com[0]), float(model.com[1]))
    if which == "gravity":
        nominal = float(loads.gravity[c]) if loads is not None and loads.gravity is not None else 0.0
        return Parameter(field_path, "load", (c, 1), nominal, "m/s^2", com, float(model.mass))
    point = tuple(float(v) for v in loads.point) if loads is not None and loads.point is not None else com
    nominal = float(loads.force[c]) if loads is not None else 0.0
    return Parameter(field_path, "load", (c, 0), nominal, "N", (point[0], point[1]))


# --- continuation --------------------------------------------------------------------------------


class Tracer(Scaled):
    """The pseudo-arclength driver: follows the problem `Varied(model, par)` over the parameter range [lo, hi]
    through folds, in (q, p) scaled by `S` (the frame length, 1 rad, the range), with the `ARCLENGTH` steps; a
    branch's LP and BP events are located on it afterwards (`trace_all`)."""

    problem: Varied

    def __init__(self, model: SpringRPRModel, par: Parameter, lo: float, hi: float):
        f = frame_of(model)
        super().__init__(Varied(model, par, f.ell), hi - lo, f.k_ref)
        self.model, self.par, self.lo, self.hi = model, par, lo, hi
        self.stopped = ""  # set when a budget ended the tracing

    def _gradient(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(grad V, hess V, d(grad V)/dp) at y in one pass."""
        _, g, H, dp = self.problem.everything(y[3], y[:3])
        return g, H, dp

    def tangent(self, y: np.ndarray, prev: np.ndarray | None) -> np.ndarray:
        _, _, Vt = np.linalg.svd(self.J(y))
        t = Vt[-1]
        if prev is not None and t @ prev < 0:
            t = -t
        return t

    def correct(self, y_pred: np.ndarray, t: np.ndarray) -> tuple[np.ndarray | None, int]:
        """Newton on (F = 0, t . (y - y_pred) / S = 0) from the predictor: (y, iterations), y None on failure.
        Torques, stiffnesses and free lengths run it in the core; anchors here (central differences in p)."""
        if self.par.kind in ("torque", "stiffness", "free_length"):
            c = np.ascontiguousarray
            y, its = _core.branch_correct(
                packed(self.model),
                self.par.kind,
                [int(i) for i in self.par.index],
                c(y_pred, float),
                c(t, float),
                self.S,
                self.fscale,
            )
            return (None, 12) if its < 0 else (y, its)
        y, before = y_pred.copy(), math.inf
        for it in range(12):
            r = np.append(self.F(y), t @ ((y - y_pred) / self.S))
            A = np.vstack([self.J(y), t])  # the last row acts on the scaled coordinates
            try:
                dY = np.linalg.solve(A, -r)
            except np.linalg.LinAlgError:
                return None, it
            y = y + dY * self.S
            if not np.all(np.isfinite(y)):
                return None, it
            big = float(np.max(np.abs(dY)))
            if big < 1e-13 or 0.5 * before < big < STALLED:  # converged, or at the noise floor (the core's rule)
                return y, it
            before = big
        return (y, 12) if np.max(np.abs(self.F(y))) < 1e-11 else (None, 12)

    def info(self, y: np.ndarray, t: np.ndarray) -> Point:
        H = self._eval(y)[2]
        return Point(float(y[3]), y[:3].copy(), t, np.linalg.eigvalsh(H))

    def short_spring(self, y: np.ndarray) -> int | None:
        l = self.problem.model_at(y[3]).lengths(y[:3])
        bad = np.flatnonzero(l < COLLAPSE * self.ell)
        return int(bad[0]) if bad.size else None

    def trace(self, y0: np.ndarray, direction: float) -> Branch:
        """One direction from the equilibrium y0 (q, p) until the range ends, a collapse or the steps' budget; a
        numerical failure (non-finite values) ends the branch there."""
        try:
            with np.errstate(all="ignore"):
                return self._trace(y0, direction)
        except np.linalg.LinAlgError:
            return Branch(
                [self.info(y0, self.tangent(y0, None))] if np.all(np.isfinite(y0)) else [], (Stop(End.NUMERICAL),)
            )

    def _trace(self, y0: np.ndarray, direction: float) -> Branch:
        t = self.tangent(y0, None)
        if t[3] * direction < 0 or (t[3] == 0 and direction < 0):
            t = -t
        br = Branch([self.info(y0, t)])
        steps = ARCLENGTH
        h, y = steps.first, y0
        travelled, tiny = 0.0, 0
        hmin, hmax = steps.min_step, steps.max_step
        for _ in range(steps.max_steps):
            y_pred = y + h * t * self.S
            y_new, its = self.correct(y_pred, t)
            # a corrector that moves far from the predictor may land on another branch: a smaller step
            if y_new is None or np.linalg.norm((y_new - y_pred) / self.S) > 0.05 * h + 1e-9:
                h /= 2
                if h < hmin:
                    br.stops = (Stop(End.FAILED),)
                    return br
                continue
            tiny = tiny + 1 if h < 1e-5 else 0
            if tiny > 50:
                br.stops = (Stop(End.DEGENERATE),)
                return br
            t_new = self.tangent(y_new, t)
            if t_new @ t < 0.9 and h > hmin * 4:  # a sharp turn: the step may have jumped to a nearby branch
                h /= 2
                continue
            new = self.info(y_new, t_new)
            old = br.points[-1]
            if np.sum(new.eig < 0) != np.sum(old.eig < 0) and new.tangent[3] * old.tangent[3] > 0 and h > 1e-4:
                # the Morse index changed with no fold between: a branch point, or a jump to another branch;
                # shrink the step until no jump is possible (branches farther apart than it)
                h /= 2
                continue
            leg = self.short_spring(y_new)
            if leg is not None and self.lo <= y_new[3] <= self.hi:
                if h > hmin * 4:  # close in on the collapse, so the branch ends as near it as the steps allow
                    h /= 4
                    continue
                br.stops = (Stop(End.COLLAPSE, leg),)
                return br
            y, t = y_new, t_new
            if not self.lo <= y[3] <= self.hi:
                br.stops = (Stop(End.LEFT),)
                br.points.append(self.info(y, t))
                return br
            br.points.append(self.info(y, t))
            travelled += h
            back = (y - y0) / self.S
            back[2] = math.remainder(back[2], 2 * math.pi)  # phi modulo 2 pi: a branch may wind round in phi
            if travelled > 10 * h and np.linalg.norm(back) < 1.5 * h:
                br.stops = (Stop(End.CLOSED),)
                return br
            h = min(hmax, h * steps.grow) if its <= 3 else (h * 0.7 if its > 6 else h)
        br.stops = (Stop(End.BUDGET),)
        return br

    def augmented_det(self, pt: Point) -> float:
        y = np.append(pt.q, pt.p)
        return float(np.linalg.det(np.vstack([self.J(y), pt.tangent])))

    def locate_fold(self, a: Point, b: Point) -> tuple[np.ndarray, float]:
        """Newton on (F = 0, H v = 0, v.v = 1) from the midpoint of a fold-bracketing step; ((q, p), residual)."""
        return self.refine_fold(np.append((a.q + b.q) / 2, (a.p + b.p) / 2))


# A fold located on the extended system lies within ~ residual^(1/3) ~ 1e-5 (scaled) of a pitchfork along its null
# vector: another branch this close through a fold, changing its index there, crosses it there
CROSSING = 1e-4

MAX_RESTARTS = 3  # rounds of new starts from complete sets where the traced branches miss equilibria
PROBES = 9  # values of the parameter, besides the midpoints between events, where the count is compared


def probe_values(lo: float, hi: float, events: list[float]) -> list[float]:
    """Where the traced branches are counted against a complete set: a grid inside the range and the midpoints
    between consecutive events (distinct to 1e-9 of the range)."""
    span = hi - lo
    ps = sorted({round((p - lo) / span, 9) for p in events if lo < p < hi})
    edges = [0.0, *ps, 1.0]
    # off-centre by the golden section, so that no probe falls on the nominal value (a point of every branch)
    mids = [a + 0.381966 * (b - a) for a, b in zip(edges[:-1], edges[1:]) if b - a > 1e-6]
    grid = [(k + 0.381966) / PROBES for k in range(PROBES)]
    return [lo + span * u for u in sorted(set(mids + grid))]


def crossings(branches: list[Branch], p: float) -> int:
    """How many times the branches cross the parameter value p (strictly between two points)."""
    n = 0
    for b in branches:
        P = np.array([pt.p for pt in b.points])
        n += int(np.sum((P[:-1] - p) * (P[1:] - p) < 0))
    return n


def trace_all(
    model: SpringRPRModel,
    par: Parameter,
    lo: float,
    hi: float,
    starts: list[np.ndarray],
    fresh=None,
    progress=None,
) -> tuple[list[Branch], list[Event], Tracer]:
    """Every branch through the starting equilibria (at the nominal parameter), both ways, with events; the
    branches born at branch points are followed too. `fresh(p)`: the complete set (poses) at the value p, or
    None where it is not known; where the branches cross p fewer times, its equilibria off them are traced."""
    tr = Tracer(model, par, lo, hi)
    branches: list[Branch] = []
    events: list[Event] = []
    mirrors = [m for m in symmetry.mirrors(model) if par.keeps(m)]

    # id(branch) -> (its points, their scaled (q, p) rows, their Morse indices)
    scaled: dict[int, tuple[int, np.ndarray, np.ndarray]] = {}

    def nearest(y: np.ndarray, b: Branch, turning: bool = False) -> tuple[float, np.ndarray | None]:
        """The scaled distance from y to the branch b's polyline (with `turning`, to its segments across which
        the Morse index changes; inf when none) and the unit direction of its nearest segment (None for a
        single point)."""
        Y = y / tr.S
        hit = scaled.get(id(b))
        if hit is None or hit[0] != len(b.points):
            rows = np.array([[*pt.q, pt.p] for pt in b.points]) / tr.S
            hit = (len(b.points), rows, np.array([int(np.sum(pt.eig < 0)) for pt in b.points]))
            scaled[id(b)] = hit
        P = hit[1].copy()
        P[:, 2] = Y[2] + np.remainder(P[:, 2] - Y[2] + np.pi, 2 * np.pi) - np.pi  # phi modulo 2 pi
        if len(P) == 1:  # no segment: no index change either
            return (math.inf if turning else float(np.linalg.norm(P[0] - Y))), None
        A, C = P[:-1], P[1:]
        d = C - A
        s = np.clip(np.einsum("ij,ij->i", Y - A, d) / np.maximum(np.einsum("ij,ij->i", d, d), 1e-300), 0, 1)
        gaps = np.linalg.norm(A + s[:, None] * d - Y, axis=1)
        if turning:
            gaps = np.where(hit[2][:-1] != hit[2][1:], gaps, math.inf)
        k = int(np.argmin(gaps))
        return float(gaps[k]), d[k] / max(float(np.linalg.norm(d[k])), 1e-300)

    def covered(y: np.ndarray) -> bool:
        """y lies on a traced branch: within 1e-3 (scaled) of one of its segments."""
        return any(nearest(y, b)[0] < 1e-3 for b in branches)

    def crossing(e: Event) -> int | None:
        """Another traced branch that passes through the event's point (within CROSSING, scaled) across the
        event's own branch there (their directions at more than 25 degrees), its Morse index changing there
        too: the branch point where they meet. (A branch that a slightly broken symmetry only brings near, by
        ~ asymmetry^(1/2), is smooth there: its index keeps.)"""
        y = np.append(e.q, e.p)
        _, own = nearest(y, branches[e.branch])
        for k, b in enumerate(branches):
            if k == e.branch:
                continue
            gap, other = nearest(y, b, turning=True)
            if gap < CROSSING and (own is None or other is None or abs(float(own @ other)) < 0.9):
                return k
        return None

    queue = [np.append(q, par.nominal) for q in starts]
    passed: list[np.ndarray] = []  # where traced branches cross the nominal value (exact equilibria there)

    def mark_crossings(pts: list[Point]) -> None:
        from mechsyn.statics.continuation import _newton

        m0 = par.model_at(model, par.nominal)
        for a, c in zip(pts[:-1], pts[1:]):
            if (a.p - par.nominal) * (c.p - par.nominal) <= 0 and a.p != c.p:
                s = (par.nominal - a.p) / (c.p - a.p)
                guess = a.q + s * (c.q - a.q)
                if par.kind == "torque":  # 30 full Newton steps (accepted if finite)
                    q = equilibrium_near(model, guess, torque_leg=par.index[0], torque=par.nominal, g_tol=math.inf)
                else:
                    q = _newton(m0, guess, tr.ell)
                if q is not None and np.all(np.isfinite(q)):
                    passed.append(q)

    def started(y: np.ndarray) -> bool:
        return any(_qdist(q, y[:3], tr) < 1e-6 for q in passed)

    bp_seeds: list[tuple[np.ndarray, np.ndarray]] = []
    unknown: list[Event] = []  # index changes with no fold where the fold test found no branch point

    def joined(b: Branch) -> Branch:
        """`b` cut at its first point on an already traced branch (that point kept, to join them)."""
        for k, pt in enumerate(b.points[1:], start=1):
            if covered(np.append(pt.q, pt.p)):
                return Branch(b.points[: k + 1], (Stop(End.JOINED),))
        return b

    def run() -> None:
        while queue or bp_seeds:
            if sum(len(b.points) for b in branches) >= MAX_TOTAL_POINTS:
                tr.stopped = f"the budget of {MAX_TOTAL_POINTS:,} points ran out: {len(queue) + len(bp_seeds)} branches not traced"
                break
            if queue:
                y0 = queue.pop(0)
                if started(y0) or covered(y0):
                    continue
                fwd = tr.trace(y0, +1.0)
                back = tr.trace(y0, -1.0) if not fwd.closed else Branch([fwd.points[0]])
                if y0[3] != par.nominal:  # a restart: it ends where it meets a branch already traced
                    fwd, back = joined(fwd), joined(back)
            else:
                y0, t0 = bp_seeds.pop(0)
                probe = y0 + 1e-3 * t0 * tr.S
                corr, _ = tr.correct(probe, t0)
                if corr is None or covered(corr):
                    continue
                fwd = tr.trace(corr, +1.0)
                back = tr.trace(corr, -1.0) if not fwd.closed else Branch([fwd.points[0]])
            pts = list(reversed(back.points)) + fwd.points[1:]
            for end, pt in ((back, pts[0]), (fwd, pts[-1])):
                if end.collapse is not None:  # V is not smooth there: the count changes by one
                    events.append(
                        Event("NS", float(pt.p), pt.q.copy(), len(branches), 0.0, 0.0, 0.0, collapse=end.collapse)
                    )
            mark_crossings(pts)
            b = Branch(pts, fwd.stops if fwd.closed else back.stops + fwd.stops)
            bid = len(branches)
            branches.append(b)
            if progress is not None:
                progress(None, f"{len(branches)} branches, {sum(len(x.points) for x in branches):,} points")
            for a, c in zip(pts[:-1], pts[1:]):
                if a.tangent[3] * c.tangent[3] < 0 and a.tangent @ c.tangent > 0:
                    y, res = tr.locate_fold(a, c)
                    if np.max(np.abs(y[:3] - (a.q + c.q) / 2) / tr.S[:3]) < 0.5:
                        # a fold, or the branch turning at a branch point (a pitchfork's side branches)
                        events.append(classified(tr, y, res, bid, mirrors))
                elif a.tangent @ c.tangent > 0.9 and tr.augmented_det(a) * tr.augmented_det(c) < 0:
                    y, res = _locate_bp(tr, a, c)
                    ev = classified(tr, y, res, bid, mirrors)
                    if ev.kind == "LP" and ev.mirror is None:
                        # [F_q F_p] keeps rank 3 to the fold test and no mirror is near: a jump of the tangent,
                        # unless another branch crosses here (a symmetry the mirrors do not know), seen at the end
                        unknown.append(ev)
                        continue
                    events.append(ev)
                    if ev.kind == "LP":
                        continue  # the unfolding of a pitchfork: its fold, no second branch to follow
                    _, _, Vt = np.linalg.svd(tr.J(y))
                    basis = Vt[-2:]
                    tc = a.tangent / np.linalg.norm(a.tangent)
                    other = basis[0] - (basis[0] @ tc) * tc
                    if np.linalg.norm(basis[1] - (basis[1] @ tc) * tc) > np.linalg.norm(other):
                        other = basis[1] - (basis[1] @ tc) * tc
                    if np.linalg.norm(other) > 1e-6:
                        other /= np.linalg.norm(other)
                        bp_seeds.extend([(y, other), (y, -other)])
                elif int(np.sum(a.eig < 0)) - int(np.sum(c.eig < 0)) in (-2, 2) and a.tangent @ c.tangent > 0.9:
                    # two eigenvalues through zero at once (a symmetry's double eigenvalue: no fold, and det [J; t]
                    # keeps its sign): rank [F_q F_p] <= 2 there, a branch point whatever dF/dp is
                    y, res, W = _locate_double_zero(tr, a, c)
                    events.append(double_zero(tr, y, res, bid))
                    for k in range(12):  # the branches born there leave within the null plane (p fixed to first order)
                        w = math.cos(k * math.pi / 6) * W[:, 0] + math.sin(k * math.pi / 6) * W[:, 1]
                        bp_seeds.append((y, np.append(w, 0.0)))

    run()
    # a branch component that crosses neither the nominal value nor a traced branch is found by counting:
    # where the traced branches cross a value fewer times than the complete set there has equilibria, the
    # equilibria not on a traced branch start new branches (`fresh`: the complete set at a value)
    for _ in range(MAX_RESTARTS if fresh is not None else 0):
        added = 0
        for p in probe_values(lo, hi, [e.p for e in events]):
            roots = fresh(p)
            if roots is None or crossings(branches, p) == len(roots):
                continue
            for q in roots:
                y = np.append(q, p)
                if not covered(y):
                    queue.append(y)
                    added += 1
        before = len(branches)
        if not added:
            break
        run()
        if len(branches) == before:  # the new starts were on traced branches after all: nothing more to find
            break

    # a fold or an index change where another branch crosses is a branch point, whatever the fold test says:
    # two branches meet only where [F_q F_p] loses rank (a pitchfork's point is located only to about the cube
    # root of round-off along its null vector, so the test can miss one of a symmetry the mirrors do not know)
    def crossed(e: Event) -> Event | None:
        """`e` as the branch point where another traced branch crosses it, or None."""
        meets = crossing(e) if e.kind == "LP" and e.mirror is None else None
        return None if meets is None else replace(e, kind="BP", crossing=meets)

    final = [crossed(e) or e for e in events]
    final += [c for c in map(crossed, unknown) if c is not None]  # an index change no branch crosses: a jump
    return branches, _dedupe(final, tr), tr


def _locate_double_zero(tr: Tracer, a: Point, c: Point) -> tuple[np.ndarray, float, np.ndarray]:
    """Bisection, along the step from a to c (each trial corrected onto the branch), of where the Morse index
    changes by two; (y, residual, the two eigenvectors of the scaled Hessian nearest zero (3, 2))."""
    ya, yc = np.append(a.q, a.p), np.append(c.q, c.p)
    index_a = int(np.sum(a.eig < 0))
    lo, hi, best = 0.0, 1.0, ya
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        y, _ = tr.correct(ya + mid * (yc - ya), a.tangent)
        if y is None:
            break
        best = y
        if int(np.sum(np.linalg.eigvalsh(tr._eval(y)[2]) < 0)) == index_a:
            lo = mid
        else:
            hi = mid
    lam, W = np.linalg.eigh(tr.J(best)[:, :3])
    near = np.argsort(np.abs(lam))[:2]
    return best, float(np.max(np.abs(tr.F(best)))), W[:, near]


def _locate_bp(tr: Tracer, a: Point, c: Point) -> tuple[np.ndarray, float]:
    """Bisection of det [J; t] along the step from a to c (each trial point corrected onto the branch)."""
    ya, yc = np.append(a.q, a.p), np.append(c.q, c.p)
    da = tr.augmented_det(a)
    ta = a.tangent
    lo, hi = 0.0, 1.0
    best = ya
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        guess = ya + mid * (yc - ya)
        t = ta
        y, _ = tr.correct(guess, t)
        if y is None:
            break
        pt = tr.info(y, tr.tangent(y, ta))
        d = tr.augmented_det(pt)
        best = y
        if d * da > 0:
            lo = mid
        else:
            hi = mid
    return best, float(np.max(np.abs(tr.F(best))))


def _qdist(a: np.ndarray, b: np.ndarray, tr: Tracer) -> float:
    d = (a - b) / tr.S[:3]
    d[2] = math.remainder(d[2], 2 * math.pi)
    return float(np.linalg.norm(d))


def _dedupe(events: list[Event], tr: Tracer) -> list[Event]:
    """Each event once: one of a kind at a point (within 1e-8 of the range and 1e-4 scaled), one crossing of two
    branches, and no fold at a branch point, where a pitchfork's side branches turn."""
    out: list[Event] = []

    def pair(e: Event) -> set[int] | None:
        return None if e.crossing is None else {e.branch, e.crossing}

    for e in sorted(events, key=lambda e: (e.kind, e.p)):  # BP before LP
        at = lambda o: abs(o.p - e.p) <= 1e-8 * tr.P and _qdist(o.q, e.q, tr) < 1e-4
        # the crossing of the same two branches, seen from each (located to CROSSING along the null vector)
        crossed = lambda o: (
            pair(o) is not None
            and pair(o) == pair(e)
            and np.linalg.norm((np.append(o.q - e.q, o.p - e.p)) / tr.S) < CROSSING
        )
        if any((at(o) and (o.kind == e.kind or (e.kind, o.kind) == ("LP", "BP"))) or crossed(o) for o in out):
            continue
        out.append(e)
    return out


# --- the result --------------------------------------------------------------------------------


@dataclass(frozen=True)
class ParameterInfo:
    """The parameter continued: its name (a spec path, or the torque at a base joint), unit, the spec's value
    and the range; for a load force, its point (m, platform frame)."""

    name: str
    unit: str
    nominal: float
    range: list[float]
    point: list[float] | None = None


@dataclass(frozen=True)
class BranchPoint:
    parameter: float  # the parameter's value, in its unit
    pose: Pose
    energy: float  # J
    eigenvalues: list[float]  # of the Hessian, ascending
    index: int  # Morse index
    stable: bool


@dataclass(frozen=True)
class BranchRecord:
    """One traced branch: why it ends (`end`), whether it closes on itself, its points in order."""

    id: int
    end: str
    closed: bool
    points: list[BranchPoint]


@dataclass(frozen=True)
class FoldTest:
    """|v . dF/dp| in scaled units (v the unit null vector of the Hessian; 0 at a BP) and its round-off bound."""

    value: float
    roundoff_bound: float
    value_is: str | None = None  # what `value` is at a double zero eigenvalue


@dataclass(frozen=True)
class Pitchfork:
    mirror_leg: int  # 1-based: the leg on the mirror line of the pitchfork
    asymmetry: float | None  # that mirror's asymmetry of the geometry (dimensionless)
    unfolded: bool  # an LP: the pitchfork unfolded by the asymmetry


@dataclass(frozen=True)
class EventRecord:
    """A fold (LP), branch point (BP) or a spring through zero length (NS) on a branch."""

    kind: str
    parameter: float
    pose: Pose
    branches: list[int]
    residual: float
    spring: int | None = None  # NS: the spring (1-based) that reaches zero length
    meaning: str | None = None
    fold_test: FoldTest | None = None
    pitchfork: Pitchfork | None = None
    multiplicity: int | None = None  # Hessian eigenvalues through zero, when more than one
    crosses: int | None = None  # a BP where the traced branch with this id crosses the event's branch


@dataclass(frozen=True)
class BranchesSearch:
    starts: int  # equilibria the branches start from
    nominal_equilibria: int
    energy: str  # what the points' energy is
    stopped_by: str | None = None  # a budget that ended the tracing


@dataclass(frozen=True)
class BranchesResult:
    """`mechsyn branches`: every branch through the spec's equilibria over the parameter's range, the events on
    them (LP, BP, NS), and for a torque the switching table, for a load force each stable state's capacity."""

    mechanism: str
    parameter: ParameterInfo
    branches: list[BranchRecord]
    events: list[EventRecord]
    search: BranchesSearch
    # the switching table of `mechsyn.dynamics.switching` (torque parameters; None when not computed): its rows,
    # the edges of its graph and how it was made (stable states, damping, protocol)
    switching: list[SwitchRow] | None = None
    switching_graph: list[Edge] | None = None
    switching_setup: SwitchingSetup | None = None
    # a load force parameter: each stable nominal state's capacity both ways along it (mechsyn.statics.payload)
    capacity: list[Capacity] | None = None
    angle_unit: str = "rad"  # every angle of the result (and of its JSON) is in radians
    model: SpringRPRSummary | None = None  # the resolved mechanism


def _torque_multistart(model: SpringRPRModel, par: Parameter, nominal: list[np.ndarray]):
    """p -> equilibria under the torque p found by a damped Newton multistart (from a grid over a widened search
    region and the nominal set): not proven complete, so it can only add starts (the count is compared one
    way: more roots than crossings)."""
    from mechsyn.statics.equilibria import grid_starts, search_region

    a0, R = search_region(model)
    ell = frame_of(model).ell
    k_ref = float(np.max(model.stiffness))
    pbar = model.platform.mean(axis=0)
    grid = grid_starts(a0, 1.5 * R, 300)
    # grid_starts gives platform-centroid positions; the pose origin is that point minus R(phi) pbar
    c, s_ = np.cos(grid[:, 2]), np.sin(grid[:, 2])
    grid = np.column_stack(
        [grid[:, 0] - (c * pbar[0] - s_ * pbar[1]), grid[:, 1] - (s_ * pbar[0] + c * pbar[1]), grid[:, 2]]
    )
    starts0 = np.vstack([grid, *(np.atleast_2d(q) for q in nominal)]) if nominal else grid
    leg = par.index[0]

    mp, starts0 = packed(model), np.ascontiguousarray(starts0, float)

    def at(p: float):
        q = _core.damped_newton(mp, starts0, leg, float(p), 30, 0.25 * ell)
        with np.errstate(all="ignore"):
            F = derivatives(model, q, torque_leg=leg, torque=p)[1] / np.array(
                [k_ref * ell, k_ref * ell, k_ref * ell**2]
            )
        good = np.all(np.isfinite(F), axis=1) & (np.max(np.abs(F), axis=1) < 1e-10)
        good &= np.min(model.lengths(q), axis=1) >= COLLAPSE * ell
        return list(distinct(q[good], np.array([ell, ell, 1.0]), 1e-6))

    return at


def _complete_sets(model: SpringRPRModel, par: Parameter, search: SearchSettings, nominal: list[np.ndarray]):
    """p -> the complete equilibrium set (poses (n, 3)) of the model with the parameter at p, searched as
    `search` says, or None where it is not known complete; for a torque (the equilibria search has no torque
    term) the roots a Newton multistart finds."""
    if par.kind == "torque":
        return _torque_multistart(model, par, nominal)
    from mechsyn.statics.equilibria import Search, equilibria

    def at(p: float):
        m = par.model_at(model, p)
        r = equilibria(m, search)
        assert isinstance(r.search, Search)  # the Newton search's result
        if r.search.unresolved is not None or r.search.index_check is False:
            return None  # not known complete there: no count to compare
        return on_branches(m, r)

    return at


def on_branches(model: SpringRPRModel, result: EquilibriaResult) -> list[np.ndarray]:
    """The poses of an equilibria result of `model` that branches can reach: every spring at least COLLAPSE
    frame lengths long (a branch ends, with an NS event, where a spring gets shorter)."""
    ell = frame_of(model).ell
    return [e.pose.array for e in result.equilibria if min(e.spring_lengths) >= COLLAPSE * ell]


def capacity_table(
    model: SpringRPRModel,
    par: Parameter,
    found: list[Branch],
    events: list[Event],
    stable: list[tuple[int, np.ndarray]],
    lo: float,
    hi: float,
    tr: Tracer,
) -> list[Capacity]:
    """For a load force parameter, each stable nominal state's capacity both ways: walking its branch from the
    nominal value while it stays stable, the event (LP or BP) where it stops being stable gives how much the
    force component may change (N) before the state gives way, and the gradient flow just past it where the
    platform comes to rest. A branch that leaves the range still stable carries more than the range."""
    from mechsyn.statics.payload import released

    out = []
    for sid, q0 in stable:
        home = _crossing(found, par.nominal, q0, tr)
        for sign in (-1.0, 1.0):
            d = np.zeros(2)
            d[par.index[0]] = sign
            row = Capacity(
                sid,
                [float(v) for v in q0],
                d.tolist(),
                (par.nominal - lo) if sign < 0 else (hi - par.nominal),
                unit=par.unit,
            )
            if home is None:
                out.append(replace(row, ends="no traced branch passes through it"))
                continue
            b, i = home
            br = found[b]
            pts, n = br.points, len(br.points)
            j, step = (i + 1, 1) if (pts[i + 1].p - pts[i].p) * sign > 0 else (i, -1)

            def after(j: int) -> int | None:  # the next point along the walk (a closed branch wraps round)
                k = j + step
                return k % n if br.closed else (k if 0 <= k < n else None)

            # walk while the next point is stable and the parameter keeps moving this way: a fold, or the turn of
            # a pitchfork's side branch at its branch point, ends the walk
            k = after(j)
            for _ in range(n):
                if k is None or not np.all(pts[k].eig > 0) or (pts[k].p - pts[j].p) * sign <= 0:
                    break
                j, k = k, after(k)
            if k is None:  # the branch ends still stable
                stop = (br.stops[0] if step < 0 else br.stops[-1]) if br.stops else None
                out.append(row if stop is None or stop.end is End.LEFT else replace(row, ends=str(stop)))
                continue
            e = _event_between(events, pts[j], pts[k], tr)
            if e is None:
                out.append(replace(row, ends="it stops being stable between two branch points with no event located"))
                continue
            beyond = par.model_at(model, e.p + sign * 1e-6 * max(abs(e.p - par.nominal), 1e-12))
            out.append(
                replace(
                    row,
                    capacity=abs(e.p - par.nominal),
                    fold_pose=[float(v) for v in e.q],
                    event=e.kind,
                    snaps_to=released(beyond, e.q, e.kind, tr.ell),
                )
            )
    return out


def _crossing(found: list[Branch], p0: float, q0: np.ndarray, tr: Tracer) -> tuple[int, int] | None:
    """(branch, i): the segment i..i+1 of a branch that crosses the value p0 nearest the pose q0 (within 1e-3
    scaled), or None."""
    best, where = 1e-3, None
    for b, br in enumerate(found):
        for i, (a, c) in enumerate(zip(br.points[:-1], br.points[1:])):
            if (a.p - p0) * (c.p - p0) > 0 or a.p == c.p:
                continue
            s = (p0 - a.p) / (c.p - a.p)
            dist = _qdist(a.q + s * (c.q - a.q), q0, tr)
            if dist < best:
                best, where = dist, (b, i)
    return where


def _event_between(events: list[Event], a: Point, c: Point, tr: Tracer) -> Event | None:
    """The fold or branch point nearest the step a -> c of a branch (within twice its scaled length): where the
    branch stops being stable between them. (A fold's parameter is an extremum, so it need not lie between
    a.p and c.p.)"""
    ya, yc = np.append(a.q, a.p) / tr.S, np.append(c.q, c.p) / tr.S
    length = float(np.linalg.norm(yc - ya))
    mid = 0.5 * (ya + yc)
    best, pick = 2 * length + 1e-9, None
    for e in events:
        if e.kind not in ("LP", "BP"):
            continue
        y = np.append(e.q, e.p) / tr.S
        y[2] = mid[2] + math.remainder(y[2] - mid[2], 2 * math.pi)
        dist = float(np.linalg.norm(y - mid))
        if dist < best:
            best, pick = dist, e
    return pick


def _event_doc(e: Event) -> EventRecord:
    """One event for the result: for LP and BP the fold test and its bound, the pitchfork's mirror when there is
    one; for NS (a spring through zero length, where V is not smooth) the spring."""
    ids = [e.branch] if e.crossing is None else sorted({e.branch, e.crossing})
    where = (e.kind, e.p, Pose.of(e.q), ids, e.residual)  # kind, parameter, pose, branches, residual
    if e.kind == "NS":
        return EventRecord(
            *where,
            spring=(e.collapse or 0) + 1,
            meaning="the branch ends where this spring reaches zero length (V is not smooth there); "
            "the number of equilibria changes by one",
        )
    double = e.multiplicity > 1
    return EventRecord(
        *where,
        fold_test=FoldTest(
            e.test,
            e.bound,
            "the second smallest |eigenvalue| of the scaled Hessian (two are zero here)" if double else None,
        ),
        pitchfork=None if e.mirror is None else Pitchfork(e.mirror + 1, e.asymmetry, e.kind == "LP"),
        multiplicity=e.multiplicity if double else None,
        crosses=e.crossing,
    )


def default_range(par: Parameter, model: SpringRPRModel) -> tuple[float, float]:
    """Torque or moment: +-k_ref l^2 / 4 (N m); a force: +-k_ref l / 4 (N); a length or stiffness: 0.5 to 1.5
    times it; a coordinate: +-l / 4 (about the spec's value)."""
    f = frame_of(model)
    if par.kind == "load":
        half = f.k_ref * f.ell / 4 if par.force else f.k_ref * f.ell**2 / 4
        if par.slot == 1:  # gravity: the same force range over the mass, within the spec's bound
            from mechsyn.limits import MAX_GRAVITY

            half = min(half / par.mass, MAX_GRAVITY - abs(par.nominal))
        return par.nominal - half, par.nominal + half
    if par.kind == "torque":
        t = f.k_ref * f.ell**2 / 4
        return -t, t
    if par.kind in ("stiffness", "free_length"):
        return 0.5 * par.nominal, 1.5 * par.nominal
    return par.nominal - f.ell / 4, par.nominal + f.ell / 4


@dataclass(frozen=True)
class BranchSettings:
    """How `branches` traces: `value_range`, the parameter's (low, high) in its unit, containing its nominal value
    (None: `default_range`); `search`, how the complete sets are searched, at the nominal value (the branches'
    starts) and along the range (where the branches cross a value fewer times than the set there has equilibria,
    the missing ones start new branches)."""

    value_range: tuple[float, float] | None = None
    search: SearchSettings = field(default_factory=SearchSettings)


def branches(
    model: SpringRPRModel | Spec,
    parameter: Parameter | str | None = None,
    settings: BranchSettings | None = None,
    *,
    actuator: str | None = None,
    value_range: tuple[float, float] | None = None,
    progress=None,
) -> BranchesResult:
    """Every equilibrium branch through the model's equilibria over a parameter's range (the module's theory
    page).

    Parameters
    ----------
    model : SpringRPRModel or Spec
        The spring-3rpr model (`SpringRPRModel.from_spec`), or a spec: its model, its parameter (`parameter_of`)
        and the search settings of its analysis.equilibria are then read from it.
    parameter : Parameter or str, optional
        What varies (`parameter_of`). With a spec, a field path instead: ``mechanism.springs.stiffness`` (N/m) or
        ``.free_length`` (m; ``springs[i]`` when the spec lists three), ``mechanism.base.anchors[i][c]`` or
        ``mechanism.platform.anchors[i][c]`` (m), ``mechanism.loads.force[c]`` (N), ``.gravity[c]`` (m/s^2) or
        ``.moment`` (N m). Exactly one of `parameter` and `actuator`.
    settings : BranchSettings, optional
        The range and the search settings (default: the default range and search; with a spec, its search).
    actuator : str, optional
        "A1", "A2" or "A3": the parameter is a constant torque at that base joint (N m, counter-clockwise on
        the leg).
    value_range : (float, float), optional
        (low, high) of the parameter, in its unit, containing its nominal value; replaces the settings' range.
    progress : callable, optional
        Called as ``progress(None, text)`` while branches are traced.

    Returns
    -------
    BranchesResult
        The branches (points with pose (m, m, rad), energy (J), Hessian eigenvalues), the events (LP, BP, NS)
        and, for a force or gravity parameter, each stable state's capacity both ways.

    Raises
    ------
    AnalysisError
        A spec of another type, an unknown parameter, or a range that is empty, out of the supported range
        or does not contain the parameter's nominal value."""
    from mechsyn.errors import require_spec
    from mechsyn.statics.equilibria import equilibria

    if (actuator is None) == (parameter is None):
        raise AnalysisError("branches: give exactly one of a parameter and an actuator")
    if not isinstance(model, SpringRPRModel):  # a spec, at the edge: its model, parameter and search settings
        spec = require_spec(model)
        if not isinstance(spec.mechanism, SpringRPR):
            raise AnalysisError(f"mechanism.type: branches need type spring-3rpr (got {spec.mechanism.type})")
        model = SpringRPRModel.from_spec(spec)
        if not isinstance(parameter, Parameter):
            parameter = parameter_of(spec, model, actuator, parameter)
        settings = settings or BranchSettings(search=SearchSettings.of(spec))
    elif not isinstance(parameter, Parameter):
        if parameter is not None:
            raise AnalysisError(f"branches: the field path {parameter!r} needs the spec (or use parameter_of)")
        parameter = parameter_of(None, model, actuator, None)
    par, settings = parameter, settings or BranchSettings()
    rng = value_range if value_range is not None else settings.value_range
    lo, hi = rng if rng is not None else default_range(par, model)
    if not lo < hi:
        raise AnalysisError(f"--range {lo:g}:{hi:g}: LO must be below HI")
    from mechsyn.limits import MAX_COORDINATE, MAX_FORCE, MAX_GRAVITY, MAX_INERTIA, MAX_MOMENT

    load_bound = (MAX_GRAVITY if par.slot == 1 else MAX_FORCE) if par.force else MAX_MOMENT
    bound = {"torque": MAX_MOMENT, "stiffness": MAX_INERTIA, "load": load_bound}.get(par.kind, MAX_COORDINATE)
    if max(abs(lo), abs(hi)) > bound:
        raise AnalysisError(
            f"--range {lo:g}:{hi:g}: outside mechsyn's supported range (|value| <= {bound:g} {par.unit})"
        )
    if par.kind in ("stiffness", "free_length") and lo <= 0:
        raise AnalysisError(f"--range {lo:g}:{hi:g}: a {par.kind.replace('_', ' ')} must stay positive")
    if not lo <= par.nominal <= hi:
        raise AnalysisError(
            f"--range {lo:g}:{hi:g}: must contain the spec's value {par.nominal:g} {par.unit} "
            "(the branches start from its equilibria)"
        )
    nominal = equilibria(model, settings.search)
    starts = [e.pose.array for e in nominal.equilibria]
    fresh = _complete_sets(model, par, settings.search, starts)
    found, events, tr = trace_all(model, par, lo, hi, starts, fresh, progress)
    out = []
    for k, b in enumerate(found):
        pts = []
        for pt in b.points:
            V = par.fgh(model, pt.q, pt.p)[0]
            index = int(np.sum(pt.eig < 0))
            pts.append(BranchPoint(pt.p, Pose.of(pt.q), float(V), pt.eig.tolist(), index, index == 0))
        out.append(BranchRecord(k, b.end, b.closed, pts))
    ev = [_event_doc(e) for e in events]
    cap = None
    if par.force:
        stable = [(int(e.id), e.pose.array) for e in nominal.equilibria if e.stable and e.id is not None]
        cap = capacity_table(model, par, found, events, stable, lo, hi, tr)
    info = ParameterInfo(par.name, par.unit, par.nominal, [lo, hi], list(par.point) if par.force else None)
    search = BranchesSearch(
        len(starts),
        len(nominal.equilibria),
        "V - tau theta_i (theta_i in (-pi, pi]) for a torque, else V (with the loads' -F . p - M phi)",
        tr.stopped or None,
    )
    return BranchesResult(model.name, info, out, ev, search, capacity=cap, model=model_summary(model))
