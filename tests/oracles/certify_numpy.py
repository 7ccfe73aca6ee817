"""Test oracle and benchmark baseline: the certificate's box tests in numpy interval arithmetic, as they ran
before the compiled core; the cover and its bisection loop are the product's (`mechsyn.statics.certify`)."""

from __future__ import annotations


import numpy as np

from mechsyn.model.spring_rpr import SpringRPRModel
from mechsyn.statics.certify import Certificate, _certify, polar_by_default
from tests.oracles.energy_numpy import sym3_cofactors
from tests.oracles.interval_numpy import Iv, cos, sin

NEAR = 0.05  # a spring is "near collapse" in a box when its length can be below NEAR * L


# The interval quantities are stacked: a per-spring quantity is one Iv of shape (3 springs, n boxes), a
# vector (3 components, n), a matrix (3, 3, n), so each interval operation runs once on all springs and
# entries. Sums over springs or products run term by term, each addition outward-rounded.


def _spring_terms(model: SpringRPRModel, X: Iv, Y: Iv, P: Iv) -> tuple[Iv, Iv, Iv, Iv, Iv]:
    """Interval (rx, ry, dx, dy, l) of every spring over boxes, each of shape (3, n)."""
    c, s = cos(P), sin(P)
    px, py = model.platform[:, 0:1], model.platform[:, 1:2]
    rx = c * px - s * py
    ry = s * px + c * py
    dx = X + rx - model.base[:, 0:1]
    dy = Y + ry - model.base[:, 1:2]
    l = (dx.sqr() + dy.sqr()).sqrt()
    return rx, ry, dx, dy, l


def _total(v: Iv, axis: int = 0) -> Iv:
    """Sum over `axis`, term by term from zero (outward-rounded at every addition)."""
    lo, hi = np.moveaxis(v.lo, axis, 0), np.moveaxis(v.hi, axis, 0)
    out = Iv(0.0)
    for k in range(lo.shape[0]):
        out = out + Iv(lo[k], hi[k])
    return out


def _unit_terms(model: SpringRPRModel, terms, springs):
    """(rx, ry, 1/l, ux, uy, k e, k) of the `springs` (l > 0 assumed), each (springs, n)."""
    S = list(springs)
    rx, ry, dx, dy, l = (t[S] for t in terms)
    k = model.stiffness[S, None]
    inv = l.recip()
    ux, uy = (dx * inv).clip(-1, 1), (dy * inv).clip(-1, 1)
    return rx, ry, inv, ux, uy, (l - model.free_length[S, None]) * k, k


def _grad(model: SpringRPRModel, terms, springs, P: Iv) -> Iv:
    """Interval gradient (3, n) summed over `springs`, sum k_i e_i dl_i/dq, plus the loads' over phi in P."""
    rx, ry, _, ux, uy, ke, _ = _unit_terms(model, terms, springs)
    g = _total(_stack([ke * ux, ke * uy, ke * (rx * uy - ry * ux)]), axis=1)  # over the springs
    if not model.loaded:
        return g
    gx, gy, gp = g[0], g[1], g[2]
    for fx, fy, rcx, rcy in _load_points(model, P):
        gx, gy, gp = gx - fx, gy - fy, gp - (rcx * fy - rcy * fx)
    return _stack([gx, gy, gp - model.moment])


def _load_points(model: SpringRPRModel, P: Iv):
    """(Fx, Fy, (R(phi) p)_x, (R(phi) p)_y) of each load force over phi in P (the world-frame arm of its point)."""
    c, s = cos(P), sin(P)
    for fx, fy, px, py in model.forces:
        if fx != 0.0 or fy != 0.0:
            yield float(fx), float(fy), c * float(px) - s * float(py), s * float(px) + c * float(py)


_PAIRS = ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))  # the upper triangle of a symmetric 3x3
_FULL = [_PAIRS.index((min(a, b), max(a, b))) for a in range(3) for b in range(3)]  # 3x3 entry -> pair


def _hess(model: SpringRPRModel, terms, springs, P: Iv) -> Iv:
    """Interval Hessian (3, 3, n) summed over `springs`, sum k_i (g_i g_i^T + e_i d2l_i), plus the loads' over
    phi in P (F . R(phi) p in the (phi, phi) entry)."""
    rx, ry, inv, ux, uy, ke, k = _unit_terms(model, terms, springs)
    kel = ke * inv
    ur = ux * rx + uy * ry
    gv, wv = _stack([ux, uy, rx * uy - ry * ux]), _stack([-uy, ux, ur])
    A, B = [p[0] for p in _PAIRS], [p[1] for p in _PAIRS]
    term = (gv[A] * gv[B]) * k + kel * (wv[A] * wv[B])  # (6 entries, springs, n)
    last = term[5] - ke * ur  # the (phi, phi) entry's curvature term
    entries = _total(
        Iv(np.concatenate([term.lo[:5], last.lo[None]]), np.concatenate([term.hi[:5], last.hi[None]])), axis=1
    )
    if model.loaded:
        pp = entries[5]
        for fx, fy, rcx, rcy in _load_points(model, P):
            pp = pp + (rcx * fx + rcy * fy)
        entries = Iv(np.concatenate([entries.lo[:5], pp.lo[None]]), np.concatenate([entries.hi[:5], pp.hi[None]]))
    return Iv(entries.lo[_FULL].reshape(3, 3, -1), entries.hi[_FULL].reshape(3, 3, -1))


def _stack(items: list[Iv]) -> Iv:
    """Iv arrays of one shape stacked along a new first axis."""
    return Iv(np.stack([v.lo for v in items]), np.stack([v.hi for v in items]))


def _matvec(Hm: Iv, v: Iv) -> Iv:
    """Interval matrix (3, 3, n) times interval vector (3, n), term by term."""
    return Hm[:, 0] * v[0] + Hm[:, 1] * v[1] + Hm[:, 2] * v[2]


def _regular(model: SpringRPRModel, lo: np.ndarray, hi: np.ndarray, T, Tc) -> tuple[np.ndarray, np.ndarray]:
    """(excluded, one root proven) for boxes whose springs all stay long (finite Hessian bounds)."""
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    hs = Iv(-h.T, h.T)  # (3, n)
    g_c = _grad(model, Tc, range(3), Iv.point(c[:, 2]))
    HB = _hess(model, T, range(3), Iv(lo[:, 2], hi[:, 2]))
    G = g_c + _matvec(HB, hs)
    excl = ~(G.contains_zero().all(axis=0))
    # Y ~ inverse of the midpoint Hessian (any Y gives a valid Krawczyk test; a good one makes it decide), by the
    # adjugate of the symmetric 3x3 on (n,) arrays: batched LAPACK costs more for thousands of tiny matrices
    Hc = 0.5 * (HB.lo + HB.hi)  # (3, 3, n)
    hxx, hxy, hxp, hyy, hyp, hpp = Hc[0, 0], Hc[0, 1], Hc[0, 2], Hc[1, 1], Hc[1, 2], Hc[2, 2]
    *cofactors, det = sym3_cofactors(hxx, hxy, hxp, hyy, hyp, hpp)
    cof = np.stack(cofactors)  # (6 upper-triangle entries, n)
    ok = np.isfinite(det) & np.isfinite(cof).all(axis=0) & (np.abs(det) > 1e-300)
    Y = np.zeros_like(Hc)
    Y[:, :, ok] = cof[_FULL][:, ok].reshape(3, 3, -1) / det[ok]  # (3 a, 3 b, n)
    Yg = _total(g_c * Y, axis=1)  # (a, n): sum_b g_c[b] Y[a, b]
    # M[a, b] = delta_ab - sum_m HB[m, b] Y[a, m]
    M = Iv(np.eye(3)[:, :, None]) - _total(HB * Y[:, :, None, :], axis=1)
    K = Iv(c.T) - Yg + _matvec(M, hs)
    inside = ok & np.all((K.lo > lo.T) & (K.hi < hi.T), axis=0)
    disjoint = ok & np.any((K.hi < lo.T) | (K.lo > hi.T), axis=0)
    return excl | disjoint, ~excl & ~disjoint & inside


def _terms_of(model: SpringRPRModel, lo: np.ndarray, hi: np.ndarray):
    c = 0.5 * (lo + hi)
    T = _spring_terms(model, Iv(lo[:, 0], hi[:, 0]), Iv(lo[:, 1], hi[:, 1]), Iv(lo[:, 2], hi[:, 2]))
    Tc = _spring_terms(model, Iv.point(c[:, 0]), Iv.point(c[:, 1]), Iv.point(c[:, 2]))
    return T, Tc


# --- polar boxes (rho, theta, phi) about a0, for the outer part of the region ----------------------------
# With t = a0 + rho e(theta), e = (cos, sin), e_perp = (-sin, cos), spring i's vector in the frame (e, e_perp)
# is (d_r, d_t) = (rho + e.b_i, e_perp.b_i), b_i = a0 + R(phi) P_i - A_i, and r_i = R(phi) P_i has
# components (r_r, r_t). Then, with f_i = k_i (1 - L_i / l_i),
#   dV/drho = sum f_i d_r,   dV/dtheta = rho sum f_i d_t,   dV/dphi = sum f_i (r_r d_t - r_t d_r),
# and (d(d_r), d(d_t)) by (rho, theta, phi) = (1, 0), (d_t, -(d_r - rho)), (-r_t, r_r); dl = (d_r dd_r + d_t dd_t)/l,
# df = k L / l^2 dl; d(r x d) by (rho, theta, phi) = (-r_t, rho r_r, |r|^2 - (r_r d_r + r_t d_t)).
# Every quantity is computed in the rotating frame, so its interval over a box long in theta stays as
# narrow as the springs' offsets b_i make it: for springs much longer than the mechanism, the
# near-equilibria lie along a ring about a0 that Cartesian boxes could only follow at its thickness.


def _polar_terms(model: SpringRPRModel, a0: np.ndarray, P: Iv, Th: Iv, Ph: Iv):
    """Interval (d_r, d_t, r_r, r_t, l) of every spring, each (3, n), over polar boxes."""
    ct, st = cos(Th), sin(Th)
    cp, sp = cos(Ph), sin(Ph)
    px, py = model.platform[:, 0:1], model.platform[:, 1:2]
    rx = cp * px - sp * py
    ry = sp * px + cp * py
    bx = rx + (a0[0] - model.base[:, 0:1])
    by = ry + (a0[1] - model.base[:, 1:2])
    d_r = P + (ct * bx + st * by)
    d_t = ct * by - st * bx
    r_r = ct * rx + st * ry
    r_t = ct * ry - st * rx
    l = (d_r.sqr() + d_t.sqr()).sqrt()
    return d_r, d_t, r_r, r_t, l


def _polar_gradient(model: SpringRPRModel, terms, Th: Iv, Ph: Iv) -> Iv:
    """(dV/drho, dV/dtheta / rho, dV/dphi) (3, n) from `_polar_terms` (every l > 0 assumed) over theta in Th and
    phi in Ph: a load force F at p adds -(F . e, F . e_perp, F . perp(R p)), e = (cos theta, sin theta)."""
    d_r, d_t, r_r, r_t, l = terms
    f = (l - model.free_length[:, None]) * model.stiffness[:, None] * l.recip()
    G = _total(_stack([f * d_r, f * d_t, f * (r_r * d_t - r_t * d_r)]), axis=1)
    if not model.loaded:
        return G
    ct, st = cos(Th), sin(Th)
    g0, g1, g2 = G[0], G[1], G[2]
    for fx, fy, rcx, rcy in _load_points(model, Ph):
        g0 = g0 - (ct * fx + st * fy)
        g1 = g1 + (st * fx - ct * fy)
        g2 = g2 - (rcx * fy - rcy * fx)
    return _stack([g0, g1, g2 - model.moment])


def _polar_jacobian(model: SpringRPRModel, terms, P: Iv, Th: Iv, Ph: Iv) -> Iv:
    """Derivatives (3 components, 3 variables, n) of `_polar_gradient` by (rho, theta, phi) (every l > 0) over
    rho in P, theta in Th and phi in Ph."""
    d_r, d_t, r_r, r_t, l = terms
    k, L = model.stiffness[:, None], model.free_length[:, None]
    inv = l.recip()
    f = (l - L) * k * inv
    kLl2 = (inv * inv) * (k * L)
    cross = r_r * d_t - r_t * d_r
    df = [kLl2 * (inv * d_r), kLl2 * ((inv * d_t) * P), kLl2 * (inv * cross)]  # by rho, theta, phi
    rows = [
        [df[0] * d_r + f, df[1] * d_r + f * d_t, df[2] * d_r - f * r_t],
        [df[0] * d_t, df[1] * d_t - f * (d_r - P), df[2] * d_t + f * r_r],
        [
            df[0] * cross - f * r_t,
            df[1] * cross + f * (r_r * P),
            df[2] * cross + f * ((r_r.sqr() + r_t.sqr()) - (r_r * d_r + r_t * d_t)),
        ],
    ]
    J = [[_total(e) for e in row] for row in rows]
    if model.loaded:  # the loads' terms depend on theta (first two components) and phi (the last) only
        ct, st = cos(Th), sin(Th)
        for fx, fy, rcx, rcy in _load_points(model, Ph):
            J[0][1] = J[0][1] + (st * fx - ct * fy)
            J[1][1] = J[1][1] + (ct * fx + st * fy)
            J[2][2] = J[2][2] + (rcx * fx + rcy * fy)
    return _stack([_stack(row) for row in J])


def _polar_excluded(model: SpringRPRModel, a0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Polar boxes (rho, theta, phi) (n, 3), rho > 0, that hold no equilibrium: every spring stays long and a
    component of the polar gradient cannot vanish, by its direct enclosure or by the centred form
    G(c) + G'(B) [-h, h] (each valid, so their intersection is)."""
    B = [Iv(lo[:, k], hi[:, k]) for k in range(3)]
    c, h = 0.5 * (lo + hi), 0.5 * (hi - lo)
    TB = _polar_terms(model, a0, *B)
    ok = np.all(TB[4].lo > 0, axis=0) & (lo[:, 0] > 0)
    out = np.zeros(len(lo), bool)
    if not ok.any():
        return out
    direct = _polar_gradient(model, tuple(t[:, ok] for t in TB), B[1][ok], B[2][ok])
    out[ok] = np.any((direct.lo > 0) | (direct.hi < 0), axis=0)
    # the centred form where the direct enclosure does not decide (intersected with it: both hold)
    idx = np.flatnonzero(ok & ~out)
    if idx.size == 0:
        return out
    keep = ~out[ok]
    direct = direct[:, keep]
    TB = tuple(t[:, idx] for t in TB)
    Tc = _polar_terms(model, a0, *[Iv.point(c[idx, k]) for k in range(3)])
    Jb = _polar_jacobian(model, TB, B[0][idx], B[1][idx], B[2][idx])
    hs = Iv(-h[idx].T, h[idx].T)
    centred = _polar_gradient(model, Tc, Iv.point(c[idx, 1]), Iv.point(c[idx, 2])) + _matvec(Jb, hs)
    glo = np.maximum(direct.lo, centred.lo)
    ghi = np.minimum(direct.hi, centred.hi)
    out[idx] = np.any((glo > 0) | (ghi < 0), axis=0)
    return out


def _polar_hull(a0: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The Cartesian box (x, y, phi) holding each polar box (outward-rounded)."""
    P, Th = Iv(lo[:, 0], hi[:, 0]), Iv(lo[:, 1], hi[:, 1])
    X, Y = P * cos(Th) + a0[0], P * sin(Th) + a0[1]
    return (np.column_stack([X.lo, Y.lo, lo[:, 2]]), np.column_stack([X.hi, Y.hi, hi[:, 2]]))


def root_boxes(
    model: SpringRPRModel, roots: np.ndarray, R: float, rho: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For each root, the largest of a few boxes q* +- eps (eps = 1e-2 ... 1e-10 of the region size)
    in which Krawczyk proves it the only equilibrium; (lo, hi, verified mask). All boxes of all roots
    are tested in one vectorised pass."""
    roots = np.asarray(roots, float).reshape(-1, 3)
    n = len(roots)
    lo, hi = np.zeros((n, 3)), np.zeros((n, 3))
    done = np.zeros(n, bool)
    if n == 0:
        return lo, hi, done
    eps = np.array([1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10])
    half = eps[:, None] * np.array([R, R, R / rho])
    half[:, 2] = np.minimum(half[:, 2], 0.5)
    blo = (roots[None] - half[:, None]).reshape(-1, 3)  # (levels * n, 3), level-major
    bhi = (roots[None] + half[:, None]).reshape(-1, 3)
    T, Tc = _terms_of(model, blo, bhi)
    fine = np.all(T[4].lo > 0, axis=0)
    _, one = _regular(model, blo, bhi, T, Tc)
    ok = (fine & one).reshape(len(eps), n)
    first = np.argmax(ok, axis=0)  # the largest proven box of each root
    done = ok.any(axis=0)
    pick = first * n + np.arange(n)
    lo[done], hi[done] = blo[pick[done]], bhi[pick[done]]
    return lo, hi, done


def certify(
    model: SpringRPRModel,
    roots: np.ndarray,
    a0: np.ndarray,
    R: float,
    initial: int = 8,
    max_boxes: int = 2_000_000,
    progress=None,
    polar: bool | None = None,
) -> Certificate:
    """`mechsyn.statics.certify.certify` with the numpy box tests."""
    if polar is None:
        polar = polar_by_default(model, R)
    with np.errstate(all="ignore"):
        return _certify(
            model, roots, a0, R, initial, max_boxes, progress, polar, examiner=numpy_examiner, root_boxes=root_boxes
        )


def numpy_examiner(model: SpringRPRModel, a0: np.ndarray, R: float, rb_lo: np.ndarray, rb_hi: np.ndarray):
    """The box tests in numpy interval arithmetic, for `mechsyn.statics.certify._certify`."""

    def examine(lo, hi, polar):
        """(decided, proven to hold one root, Cartesian hulls lo, hi) of a chunk of boxes."""
        # the boxes' coordinates stay in (lo, hi) (polar or Cartesian); every test below runs on the
        # Cartesian box (clo, chi) that holds each, except the polar gradient test
        clo, chi = lo.copy(), hi.copy()
        if polar.any():
            clo[polar], chi[polar] = _polar_hull(a0, lo[polar], hi[polar])
        # outside the disk that holds every equilibrium
        near_pt = np.clip(a0, clo[:, :2], chi[:, :2])
        alive = np.hypot(*(near_pt - a0).T) <= R
        alive[polar] = lo[polar, 0] <= R
        T, Tc = _terms_of(model, clo, chi)
        h = 0.5 * (chi - clo)
        lmin = T[4].lo.T  # (n, 3)
        hv = Iv(-h.T, h.T)
        decided = ~alive
        proven_one = np.zeros(len(lo), bool)
        # --- inside a box proven to hold exactly one of the given roots
        for rlo, rhi in zip(rb_lo, rb_hi):
            decided |= alive & np.all(clo >= rlo, axis=1) & np.all(chi <= rhi, axis=1)
        # --- polar boxes: a component of the gradient in (rho, theta, phi) cannot vanish
        pol = np.flatnonzero(alive & ~decided & polar)
        if pol.size:
            decided[pol[_polar_excluded(model, a0, lo[pol], hi[pol])]] = True
        # --- regular boxes: every spring long enough for finite Hessian bounds
        reg = alive & ~decided & np.all(lmin > 0, axis=1)  # finite (if large) Hessian bounds
        if np.any(reg):
            idx = np.flatnonzero(reg)
            sub = lambda ts: tuple(q[:, idx] for q in ts)  # noqa: E731
            out, one = _regular(model, clo[idx], chi[idx], sub(T), sub(Tc))
            decided[idx[out | one]] = True
            proven_one[idx[one]] = True
        # --- boxes where one spring may be short (the shortest; the others must stay > 0)
        rel = lmin / model.free_length
        shortest = np.argmin(rel, axis=1)
        others_ok = np.sort(lmin, axis=1)[:, 1] > 0  # the second shortest length stays positive
        single = alive & ~decided & others_ok & (np.min(rel, axis=1) < NEAR)
        if np.any(single):
            for i in range(3):
                idx = np.flatnonzero(single & (shortest == i))
                if idx.size == 0:
                    continue
                others = [j for j in range(3) if j != i]
                sub = lambda ts: tuple(q[:, idx] for q in ts)  # noqa: E731
                Ts, Tcs = sub(T), sub(Tc)
                g_c = _grad(model, Tcs, others, Iv.point(0.5 * (clo[idx, 2] + chi[idx, 2])))
                HB = _hess(model, Ts, others, Iv(clo[idx, 2], chi[idx, 2]))
                G = g_c + _matvec(HB, hv[:, idx])
                G = [G[0], G[1], G[2]]
                rx, ry = Ts[0][i], Ts[1][i]
                m = G[2] - (rx * G[1] - ry * G[0])
                excl = ~m.contains_zero()
                # |G_t| against spring i's force range k |l - L|
                dist = lambda v: np.maximum(0.0, np.maximum(v.lo, -v.hi))
                g_lo = np.hypot(dist(G[0]), dist(G[1]))
                g_hi = np.hypot(G[0].mag(), G[1].mag())
                l = Ts[4][i]
                k, L = float(model.stiffness[i]), float(model.free_length[i])
                short = l.hi < L
                f_lo = k * (L - l.hi)
                f_hi = k * (L - np.maximum(l.lo, 0.0))
                excl |= short & ((g_hi < f_lo) | (g_lo > f_hi))
                decided[idx[excl]] = True
        return decided, proven_one, clo, chi

    return examine
