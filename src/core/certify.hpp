// The box tests of the equilibrium certificate (interval Krawczyk), box by box. The proof's cover, its
// bisection loop and the matching of proven roots stay in mechsyn.statics.certify; docs/theory/certificate.md
// derives each test. Every quantity is an Interval (interval.hpp: outward rounding in round-to-nearest).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>

#include "interval.hpp"
#include "potential.hpp"

namespace mechsyn {

using I = Interval;

constexpr double NEAR = 0.05;  // a spring is "near collapse" in a box when its length can be below NEAR * L

struct Box {
    double lo[3], hi[3];
};

// The per-spring geometry of the three springs over a box (x, y, phi) (intervals) or at a point.
struct BoxTerms {
    SpringGeometry<I> s[3];
    I c, s_;  // cos phi, sin phi
};

inline BoxTerms box_terms(const Springs& m, const I& X, const I& Y, const I& P) {
    const I c = cos(P), s = sin(P);
    BoxTerms T;
    for (int i = 0; i < 3; ++i) T.s[i] = spring_geometry(m.s[i], X, Y, c, s);
    T.c = c, T.s_ = s;
    return T;
}

// Gradient (3) and Hessian (upper triangle, 6) of the springs in `use` (a mask of three) and the loads from
// their terms.
inline void box_derivatives(const Springs& m, const BoxTerms& T, const bool use[3], I g[3], I h[6]) {
    for (int a = 0; a < 3; ++a) g[a] = I(0.0);
    for (int p = 0; p < 6; ++p) h[p] = I(0.0);
    for (int i = 0; i < 3; ++i) {
        if (!use[i]) continue;
        I kee, gi[3], hi[6];
        spring_terms(m.s[i], T.s[i], kee, gi, hi);
        for (int a = 0; a < 3; ++a) g[a] += gi[a];
        for (int p = 0; p < 6; ++p) h[p] += hi[p];
    }
    if (m.load.active()) add_load_derivatives(m.load, T.c, T.s_, g, h);
}

inline const I& entry(const I h[6], int a, int b) {
    static const int full[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    return h[full[3 * a + b]];
}

// H(B) [-h, h] per component, term by term
inline void matvec(const I h[6], const I v[3], I out[3]) {
    for (int a = 0; a < 3; ++a) out[a] = entry(h, a, 0) * v[0] + entry(h, a, 1) * v[1] + entry(h, a, 2) * v[2];
}

// Regular box (every spring length bounded away from 0): exclusion by the centred form and the Krawczyk test.
// Sets excluded (no equilibrium in the box) or one (exactly one).
inline void regular(const Springs& m, const Box& b, const BoxTerms& T, const BoxTerms& Tc, bool& excluded, bool& one) {
    const bool all[3] = {true, true, true};
    I gc[3], hc[6], gB[3], hB[6];
    box_derivatives(m, Tc, all, gc, hc);
    box_derivatives(m, T, all, gB, hB);
    double c[3], hw[3];
    I hs[3];
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5 * (b.lo[a] + b.hi[a]);
        hw[a] = 0.5 * (b.hi[a] - b.lo[a]);
        hs[a] = I(-hw[a], hw[a]);
    }
    I Hh[3];
    matvec(hB, hs, Hh);
    bool excl = false;
    for (int a = 0; a < 3; ++a) excl = excl || !(gc[a] + Hh[a]).contains_zero();
    // Y ~ inverse of the midpoint Hessian, by the adjugate (any Y gives a valid test; a good one decides)
    double hm[6];
    for (int p = 0; p < 6; ++p) hm[p] = hB[p].mid();
    const double c00 = hm[3] * hm[5] - hm[4] * hm[4], c01 = hm[2] * hm[4] - hm[1] * hm[5];
    const double c02 = hm[1] * hm[4] - hm[2] * hm[3], c11 = hm[0] * hm[5] - hm[2] * hm[2];
    const double c12 = hm[2] * hm[1] - hm[0] * hm[4], c22 = hm[0] * hm[3] - hm[1] * hm[1];
    const double det = hm[0] * c00 + hm[1] * c01 + hm[2] * c02;
    const double cof[6] = {c00, c01, c02, c11, c12, c22};
    bool ok = std::isfinite(det) && std::fabs(det) > 1e-300;
    for (double v : cof) ok = ok && std::isfinite(v);
    bool inside = false, disjoint = false;
    if (ok) {
        double Y[9];
        static const int full[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
        for (int e = 0; e < 9; ++e) Y[e] = cof[full[e]] / det;
        inside = true;
        for (int a = 0; a < 3; ++a) {
            I Yg(0.0);
            for (int bb = 0; bb < 3; ++bb) Yg += gc[bb] * I(Y[3 * a + bb]);
            I Mh(0.0);
            for (int bb = 0; bb < 3; ++bb) {
                I s(0.0);
                for (int k = 0; k < 3; ++k) s += entry(hB, k, bb) * I(Y[3 * a + k]);
                Mh += (I(a == bb ? 1.0 : 0.0) - s) * hs[bb];
            }
            const I K = (I(c[a]) - Yg) + Mh;
            inside = inside && (K.lo > b.lo[a] && K.hi < b.hi[a]);
            disjoint = disjoint || (K.hi < b.lo[a] || K.lo > b.hi[a]);
        }
    }
    excluded = excl || disjoint;
    one = !excl && !disjoint && ok && inside;
}

// --- polar boxes (rho, theta, phi) about a0 --------------------------------------------------------------

struct PolarTerms {
    I d_r[3], d_t[3], r_r[3], r_t[3], l[3];
    I ct, st, cp, sp;  // cos, sin of theta and phi
};

inline PolarTerms polar_terms(const Springs& m, double a0x, double a0y, const I& P, const I& Th, const I& Ph) {
    const I ct = cos(Th), st = sin(Th), cp = cos(Ph), sp = sin(Ph);
    PolarTerms T;
    T.ct = ct, T.st = st, T.cp = cp, T.sp = sp;
    for (int i = 0; i < 3; ++i) {
        const Spring& s = m.s[i];
        const I rx = cp * I(s.px) - sp * I(s.py);
        const I ry = sp * I(s.px) + cp * I(s.py);
        const I bx = rx + (I(a0x) - I(s.ax));
        const I by = ry + (I(a0y) - I(s.ay));
        T.d_r[i] = P + (ct * bx + st * by);
        T.d_t[i] = ct * by - st * bx;
        T.r_r[i] = ct * rx + st * ry;
        T.r_t[i] = ct * ry - st * rx;
        T.l[i] = sqrt(sqr(T.d_r[i]) + sqr(T.d_t[i]));
    }
    return T;
}

// (dV/drho, dV/dtheta / rho, dV/dphi) with f_i = k_i (1 - L_i / l_i) (every l > 0). A force F at the platform
// point p adds -(F . e, F . e_perp, F . perp(R p)), e = (cos theta, sin theta); the moment M adds -M to the last.
inline void polar_gradient(const Springs& m, const PolarTerms& T, I G[3]) {
    G[0] = G[1] = G[2] = I(0.0);
    for (int i = 0; i < 3; ++i) {
        const I f = (T.l[i] - I(m.s[i].L)) * I(m.s[i].k) * recip(T.l[i]);
        G[0] += f * T.d_r[i];
        G[1] += f * T.d_t[i];
        G[2] += f * (T.r_r[i] * T.d_t[i] - T.r_t[i] * T.d_r[i]);
    }
    const Load& ld = m.load;
    if (!ld.active()) return;
    for_each_load_force(ld, T.cp, T.sp, [&](const I& fx, const I& fy, const I& rcx, const I& rcy) {
        G[0] -= fx * T.ct + fy * T.st;
        G[1] += fx * T.st - fy * T.ct;
        G[2] += fx * rcy - fy * rcx;
    });
    G[2] -= I(ld.mz);
}

// derivatives J[a][b] of the polar gradient component a by variable b (rho, theta, phi), every l > 0
inline void polar_jacobian(const Springs& m, const PolarTerms& T, const I& P, I J[3][3]) {
    for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) J[a][b] = I(0.0);
    for (int i = 0; i < 3; ++i) {
        const I k(m.s[i].k), L(m.s[i].L);
        const I &d_r = T.d_r[i], &d_t = T.d_t[i], &r_r = T.r_r[i], &r_t = T.r_t[i];
        const I inv = recip(T.l[i]);
        const I f = (T.l[i] - L) * k * inv;
        const I kLl2 = (inv * inv) * (k * L);
        const I cross = r_r * d_t - r_t * d_r;
        const I df[3] = {kLl2 * (inv * d_r), kLl2 * ((inv * d_t) * P), kLl2 * (inv * cross)};
        J[0][0] += df[0] * d_r + f;
        J[0][1] += df[1] * d_r + f * d_t;
        J[0][2] += df[2] * d_r - f * r_t;
        J[1][0] += df[0] * d_t;
        J[1][1] += df[1] * d_t - f * (d_r - P);
        J[1][2] += df[2] * d_t + f * r_r;
        J[2][0] += df[0] * cross - f * r_t;
        J[2][1] += df[1] * cross + f * (r_r * P);
        J[2][2] += df[2] * cross + f * ((sqr(r_r) + sqr(r_t)) - (r_r * d_r + r_t * d_t));
    }
    // the loads' terms depend on theta (the first two components) and phi (the last) only
    const Load& ld = m.load;
    if (!ld.active()) return;
    for_each_load_force(ld, T.cp, T.sp, [&](const I& fx, const I& fy, const I& rcx, const I& rcy) {
        J[0][1] += fx * T.st - fy * T.ct;
        J[1][1] += fx * T.ct + fy * T.st;
        J[2][2] += fx * rcx + fy * rcy;
    });
}

// A polar box (rho > 0) with no equilibrium: every spring stays long and a component of the polar gradient
// cannot vanish, by its direct enclosure or by the centred form G(c) + G'(B) [-h, h] (both hold: intersected).
inline bool polar_excluded(const Springs& m, double a0x, double a0y, const Box& b) {
    const I P(b.lo[0], b.hi[0]), Th(b.lo[1], b.hi[1]), Ph(b.lo[2], b.hi[2]);
    const PolarTerms TB = polar_terms(m, a0x, a0y, P, Th, Ph);
    if (!(b.lo[0] > 0.0)) return false;
    for (int i = 0; i < 3; ++i)
        if (!(TB.l[i].lo > 0.0)) return false;
    I direct[3];
    polar_gradient(m, TB, direct);
    for (int a = 0; a < 3; ++a)
        if (!direct[a].contains_zero()) return true;
    double c[3], h[3];
    for (int a = 0; a < 3; ++a) c[a] = 0.5 * (b.lo[a] + b.hi[a]), h[a] = 0.5 * (b.hi[a] - b.lo[a]);
    const PolarTerms Tc = polar_terms(m, a0x, a0y, I(c[0]), I(c[1]), I(c[2]));
    I Gc[3], J[3][3];
    polar_gradient(m, Tc, Gc);
    polar_jacobian(m, TB, P, J);
    for (int a = 0; a < 3; ++a) {
        const I centred = Gc[a] + (J[a][0] * I(-h[0], h[0]) + J[a][1] * I(-h[1], h[1]) + J[a][2] * I(-h[2], h[2]));
        const double lo = std::max(direct[a].lo, centred.lo), hi = std::min(direct[a].hi, centred.hi);
        if (lo > 0.0 || hi < 0.0) return true;
    }
    return false;
}

// The Cartesian box (x, y, phi) holding a polar box.
inline Box polar_hull(double a0x, double a0y, const Box& b) {
    const I P(b.lo[0], b.hi[0]), Th(b.lo[1], b.hi[1]);
    const I X = P * cos(Th) + I(a0x), Y = P * sin(Th) + I(a0y);
    return Box{{X.lo, Y.lo, b.lo[2]}, {X.hi, Y.hi, b.hi[2]}};
}

// A box where spring i (the shortest) may collapse and the others stay long: two necessary conditions of a
// smooth equilibrium that do not involve spring i. The other springs' moment about B_i must vanish, and their
// force |G_t| must equal spring i's k_i |l_i - L_i|. Returns true when either provably fails.
inline bool collapse_excluded(const Springs& m, int i, const BoxTerms& T, const BoxTerms& Tc, const I hs[3]) {
    bool use[3] = {true, true, true};
    use[i] = false;
    I gc[3], hc[6], gB[3], hB[6];
    box_derivatives(m, Tc, use, gc, hc);
    box_derivatives(m, T, use, gB, hB);
    I Hh[3], G[3];
    matvec(hB, hs, Hh);
    for (int a = 0; a < 3; ++a) G[a] = gc[a] + Hh[a];
    const I& rx = T.s[i].rx;
    const I& ry = T.s[i].ry;
    const I moment = G[2] - (rx * G[1] - ry * G[0]);
    if (!moment.contains_zero()) return true;
    // |G_t| against spring i's force range, each bound rounded outwards (hypot is within 1 ulp)
    auto dist = [](const I& v) { return std::max(0.0, std::max(v.lo, -v.hi)); };
    const double g_lo = down(down(std::hypot(dist(G[0]), dist(G[1]))));
    const double g_hi = up(up(std::hypot(G[0].mag(), G[1].mag())));
    const I& l = T.s[i].l;
    const double k = m.s[i].k, L = m.s[i].L;
    if (!(l.hi < L)) return false;
    const double f_lo = down(k * down(L - l.hi));
    const double f_hi = up(k * up(L - std::max(l.lo, 0.0)));
    return g_hi < f_lo || g_lo > f_hi;
}

struct Examined {
    bool decided, one;
    Box hull;
};

// One box of the cover: Cartesian (x, y, phi) or polar (rho, theta, phi) about a0. `roots`: boxes proven to
// hold exactly one of the given roots (a box inside one is decided).
inline Examined examine(const Springs& m, double a0x, double a0y, double R, const Box& b, bool polar,
                        const Box* roots, std::size_t n_roots) {
    Examined out{false, false, polar ? polar_hull(a0x, a0y, b) : b};
    const Box& cb = out.hull;
    // outside the disk that holds every equilibrium
    bool alive;
    if (polar) {
        alive = b.lo[0] <= R;
    } else {
        const double nx = std::clamp(a0x, cb.lo[0], cb.hi[0]) - a0x, ny = std::clamp(a0y, cb.lo[1], cb.hi[1]) - a0y;
        alive = std::hypot(nx, ny) <= R;
    }
    if (!alive) return out.decided = true, out;
    for (std::size_t r = 0; r < n_roots; ++r) {
        bool in = true;
        for (int a = 0; a < 3; ++a) in = in && cb.lo[a] >= roots[r].lo[a] && cb.hi[a] <= roots[r].hi[a];
        if (in) return out.decided = true, out;
    }
    if (polar && polar_excluded(m, a0x, a0y, b)) return out.decided = true, out;
    const BoxTerms T = box_terms(m, I(cb.lo[0], cb.hi[0]), I(cb.lo[1], cb.hi[1]), I(cb.lo[2], cb.hi[2]));
    double c[3];
    I hs[3];
    for (int a = 0; a < 3; ++a) {
        c[a] = 0.5 * (cb.lo[a] + cb.hi[a]);
        const double h = 0.5 * (cb.hi[a] - cb.lo[a]);
        hs[a] = I(-h, h);
    }
    const BoxTerms Tc = box_terms(m, I(c[0]), I(c[1]), I(c[2]));
    double lmin[3];
    for (int i = 0; i < 3; ++i) lmin[i] = T.s[i].l.lo;
    if (lmin[0] > 0.0 && lmin[1] > 0.0 && lmin[2] > 0.0) {
        bool excluded, one;
        regular(m, cb, T, Tc, excluded, one);
        out.decided = excluded || one;
        out.one = one;
        if (out.decided) return out;
    }
    // one spring may be short (the shortest relative to its free length; the others stay > 0)
    int shortest = 0;
    double rel[3];
    for (int i = 0; i < 3; ++i) rel[i] = lmin[i] / m.s[i].L;
    for (int i = 1; i < 3; ++i)
        if (rel[i] < rel[shortest]) shortest = i;
    double sorted[3] = {lmin[0], lmin[1], lmin[2]};
    std::sort(sorted, sorted + 3);
    if (sorted[1] > 0.0 && rel[shortest] < NEAR && collapse_excluded(m, shortest, T, Tc, hs)) out.decided = true;
    return out;
}

}  // namespace mechsyn
