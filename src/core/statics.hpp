// The equilibrium search's hot loops, pose by pose: Newton multistart, guarded polish, extended-precision
// polish, and Newton in collapse coordinates. The algorithms and their tolerances are described in
// docs/theory/equilibria.md; the Python modules mechsyn.statics.{equilibria,verify,collapse} orchestrate them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "potential.hpp"

namespace mechsyn {

constexpr double NaN = std::numeric_limits<double>::quiet_NaN();

// max and min that propagate NaN (as numpy's maximum and minimum do)
template <class T>
inline T nmax(T a, T b) { return (a != a || b != b) ? T(NaN) : std::max(a, b); }
template <class T>
inline T nmin(T a, T b) { return (a != a || b != b) ? T(NaN) : std::min(a, b); }

inline double max_stiffness(const Springs& m) { return std::max(std::max(m.s[0].k, m.s[1].k), m.s[2].k); }

// Newton on grad V = 0 from n starts q0 (n, 3). A start that converges (every gradient component below `tol`
// relative to the force scale f0 = max k R, and f0 R for the moment) writes its pose to q (n, 3) and sets
// done; a start that leaves |t - a0| <= 1.5 R, meets a non-finite value or is still running after `maxit`
// iterations is dropped. Steps are capped at R/4 in t and 0.5 rad in phi; where the Hessian is numerically
// singular (|det| below 1e-14 of its scale) a short scaled gradient step is taken instead.
inline void newton_multistart(const Springs& m, const double* q0, std::size_t n, double R, double a0x, double a0y,
                              int maxit, double tol, double* q, std::uint8_t* done) {
    const Elements el{&m};
    const double f0 = max_stiffness(m) * R;
    const double sx_ = 1.0 / f0, sp_ = 1.0 / (f0 * R), det_scale = R / std::pow(f0, 3.0);
    const double max_t = 0.25 * R, max_phi = 0.5, far = std::pow(1.5 * R, 2.0);
    for (std::size_t j = 0; j < n; ++j) {
        double x = q0[3 * j], y = q0[3 * j + 1], p = q0[3 * j + 2];
        q[3 * j] = x, q[3 * j + 1] = y, q[3 * j + 2] = p;
        done[j] = 0;
        for (int it = 0; it < maxit; ++it) {
            const Derivatives<double> D = derivatives(el, x, y, p);
            const double res = nmax(nmax(std::fabs(D.g[0]), std::fabs(D.g[1])) * sx_, std::fabs(D.g[2]) * sp_);
            const bool finite = std::isfinite(res + D.h[5] + D.h[0] + D.h[3]);
            if (res < tol) {
                q[3 * j] = x, q[3 * j + 1] = y, q[3 * j + 2] = p;
                done[j] = 1;
                break;
            }
            double s[3];
            const double det = solve_sym3(D.h, D.g, s);  // H s = grad V: the Newton step is -s
            if (!(std::fabs(det) * det_scale >= 1e-14)) {  // (nearly) singular Hessian, or not finite
                s[0] = D.g[0] * (sx_ * 0.05 * R);
                s[1] = D.g[1] * (sx_ * 0.05 * R);
                s[2] = D.g[2] * (sp_ * 0.05);
            }
            const double f = nmin(1.0, nmin(max_t / std::sqrt(s[0] * s[0] + s[1] * s[1]), max_phi / std::fabs(s[2])));
            x -= s[0] * f;
            y -= s[1] * f;
            p -= s[2] * f;
            const double dx = x - a0x, dy = y - a0y;
            if (!(finite && dx * dx + dy * dy <= far)) break;
        }
    }
}

// Damped Newton on grad V = 0 of the springs and a torque tau (N m) at base joint `leg`, from the poses q (n, 3),
// in place, for `iterations` steps: each the Newton step -H^-1 grad V (none where H is singular or a value is not
// finite), scaled down to at most max_t in t and 0.5 rad in phi (the torque branches' multistart).
inline void damped_newton(const Springs& m, int leg, double tau, double* q, std::size_t n, int iterations,
                          double max_t) {
    Elements el{&m};
    el.torque_leg = leg;
    el.tau = tau;
    for (std::size_t j = 0; j < n; ++j) {
        double* x = q + 3 * j;
        for (int it = 0; it < iterations; ++it) {
            const Derivatives<double> D = derivatives(el, x[0], x[1], x[2]);
            bool finite = true;
            for (double v : D.g) finite = finite && std::isfinite(v);
            for (double v : D.h) finite = finite && std::isfinite(v);
            if (!finite) continue;
            double s[3];
            const double det = solve_sym3(D.h, D.g, s);
            if (!(std::isfinite(det) && std::fabs(det) > 1e-300)) continue;
            const double size = std::max(std::max(std::fabs(s[0]), std::fabs(s[1])) / max_t, std::fabs(s[2]) / 0.5);
            const double f = std::max(1.0, size);
            for (int a = 0; a < 3; ++a) x[a] -= s[a] / f;
        }
    }
}

// Full Newton steps on grad V = 0 (the springs and a torque tau at base joint leg, or none for leg -1) from q,
// in place: converged when every step component is at most step_abs[a] + step_rel (1 + max |q|), or, after
// maxit steps, when max |grad V| <= g_tol. Returns false where it is singular, not finite, or not converged.
inline bool newton_point(const Springs& m, int leg, double tau, double q[3], int maxit, const double step_abs[3],
                         double step_rel, double g_tol) {
    Elements el{&m};
    el.torque_leg = leg;
    el.tau = tau;
    for (int it = 0; it < maxit; ++it) {
        const Derivatives<double> D = derivatives(el, q[0], q[1], q[2]);
        double s[3];
        const double det = solve_sym3(D.h, D.g, s);
        if (!(std::isfinite(det) && det != 0.0)) return false;
        for (int a = 0; a < 3; ++a) q[a] -= s[a];
        const double qmax = std::max(std::max(std::fabs(q[0]), std::fabs(q[1])), std::fabs(q[2]));
        bool small = std::isfinite(qmax);
        if (!small) return false;
        for (int a = 0; a < 3; ++a) small = small && std::fabs(s[a]) <= step_abs[a] + step_rel * (1 + qmax);
        if (small) return true;
    }
    const Derivatives<double> D = derivatives(el, q[0], q[1], q[2]);
    return std::max(std::max(std::fabs(D.g[0]), std::fabs(D.g[1])), std::fabs(D.g[2])) <= g_tol;
}

// Solve the 4 x 4 system A x = b (row-major) by Gaussian elimination with partial pivoting (as LAPACK gesv);
// false where a pivot is exactly zero or not finite.
inline bool solve4(double A[16], double b[4], double x[4]) {
    int perm[4] = {0, 1, 2, 3};
    for (int c = 0; c < 4; ++c) {
        int piv = c;
        for (int r = c + 1; r < 4; ++r)
            if (std::fabs(A[4 * perm[r] + c]) > std::fabs(A[4 * perm[piv] + c])) piv = r;
        std::swap(perm[c], perm[piv]);
        const double d = A[4 * perm[c] + c];
        if (d == 0.0 || !std::isfinite(d)) return false;
        for (int r = c + 1; r < 4; ++r) {
            const double f = A[4 * perm[r] + c] / d;
            for (int k = c; k < 4; ++k) A[4 * perm[r] + k] -= f * A[4 * perm[c] + k];
            b[perm[r]] -= f * b[perm[c]];
        }
    }
    for (int c = 3; c >= 0; --c) {
        double v = b[perm[c]];
        for (int k = c + 1; k < 4; ++k) v -= A[4 * perm[c] + k] * x[k];
        x[c] = v / A[4 * perm[c] + c];
    }
    return true;
}

// What a branch varies: a torque at base joint `leg` (kind 0), or the stiffness (1) or free length (2) of the
// springs in `legs` (a mask).
struct BranchParameter {
    int kind;
    int leg;
    bool legs[3];
};

// F = grad V / fscale and J = dF/dY (3 x 4, Y = y / S) at y = (x, y, phi, p) for a branch parameter.
inline void branch_FJ(const Springs& m, const BranchParameter& par, const double* y, const double S[4],
                      const double fscale[3], double F[3], double J[12]) {
    Springs mp = m;
    Elements el{&mp};
    if (par.kind == 0) {
        el.torque_leg = par.leg, el.tau = y[3];
    } else {
        for (int i = 0; i < 3; ++i)
            if (par.legs[i]) (par.kind == 1 ? mp.s[i].k : mp.s[i].L) = y[3];
    }
    const Derivatives<double> D = derivatives(el, y[0], y[1], y[2]);
    const double c = std::cos(y[2]), s = std::sin(y[2]);
    double dF[3] = {0.0, 0.0, 0.0};
    if (par.kind == 0) {  // d(-tau theta)/dtau = -theta: dF/dtau = -grad theta
        double theta, gt[3], ht[6];
        leg_angle_terms(spring_geometry(mp.s[par.leg], y[0], y[1], c, s), theta, gt, ht);
        for (int a = 0; a < 3; ++a) dF[a] = -gt[a];
    } else {  // stiffness: e_i dl_i; free length: -k_i dl_i
        for (int i = 0; i < 3; ++i) {
            if (!par.legs[i]) continue;
            const SpringGeometry<double> G = spring_geometry(mp.s[i], y[0], y[1], c, s);
            double dl[3], d2l[6];
            length_terms(G, dl, d2l);
            const double w = par.kind == 1 ? G.l - mp.s[i].L : -mp.s[i].k;
            for (int a = 0; a < 3; ++a) dF[a] += w * dl[a];
        }
    }
    static const int full[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    for (int a = 0; a < 3; ++a) {
        F[a] = D.g[a] / fscale[a];
        for (int b = 0; b < 3; ++b) J[4 * a + b] = D.h[full[3 * a + b]] * S[b] / fscale[a];
        J[4 * a + 3] = dF[a] * S[3] / fscale[a];
    }
}

// The pseudo-arclength corrector of a branch: Newton on (F(y) = 0, t . (y - y_pred) / S = 0) in the scaled
// coordinates Y = y / S. Returns the iterations used, y in place; -1 where it failed (singular, not finite,
// or not converged to |F| < 1e-11). Converged when a step is below 1e-13, or below STALLED and no smaller
// than half the one before: Newton has reached the noise of F over [J; t]'s conditioning (near a fold of two
// small eigenvalues 1e-13 is out of reach, and the step control would take every correction for a hard one).
constexpr double STALLED = 1e-9;

inline int branch_correct(const Springs& m, const BranchParameter& par, double y[4], const double y_pred[4],
                          const double t[4], const double S[4], const double fscale[3]) {
    double before = std::numeric_limits<double>::infinity();
    for (int it = 0; it < 12; ++it) {
        double F[3], J[12];
        branch_FJ(m, par, y, S, fscale, F, J);
        double A[16], r[4], dY[4];
        for (int a = 0; a < 3; ++a) {
            for (int b = 0; b < 4; ++b) A[4 * a + b] = J[4 * a + b];
            r[a] = -F[a];
        }
        double tr = 0.0;
        for (int b = 0; b < 4; ++b) A[12 + b] = t[b], tr += t[b] * ((y[b] - y_pred[b]) / S[b]);
        r[3] = -tr;
        if (!solve4(A, r, dY)) return -1;
        double big = 0.0;
        for (int b = 0; b < 4; ++b) {
            y[b] += dY[b] * S[b];
            if (!std::isfinite(y[b])) return -1;
            big = std::max(big, std::fabs(dY[b]));
        }
        if (big < 1e-13 || (big < STALLED && big > 0.5 * before)) return it;
        before = big;
    }
    double F[3], J[12];
    branch_FJ(m, par, y, S, fscale, F, J);
    const double Fmax = std::max(std::max(std::fabs(F[0]), std::fabs(F[1])), std::fabs(F[2]));
    return Fmax < 1e-11 ? 12 : -1;
}

// max |grad V| of one evaluation (inf where not finite)
template <class T>
inline T residual_of(const Derivatives<T>& D) {
    const T r = nmax(nmax(std::fabs(D.g[0]), std::fabs(D.g[1])), std::fabs(D.g[2]));
    return std::isfinite(r) ? r : std::numeric_limits<T>::infinity();
}

// Guarded full Newton steps on the poses q (n, 3), in place: a step is kept only where it lowers
// max |grad V|, so a polish never walks a root away. Writes each pose's residual to res (n,).
inline void polish(const Springs& m, double* q, std::size_t n, int steps, double* res) {
    const Elements el{&m};
    for (std::size_t j = 0; j < n; ++j) {
        double* x = q + 3 * j;
        Derivatives<double> D = derivatives(el, x[0], x[1], x[2]);
        double r = residual_of(D);
        for (int it = 0; it < steps; ++it) {
            const double b[3] = {-D.g[0], -D.g[1], -D.g[2]};
            double s[3];
            solve_sym3(D.h, b, s);
            const double t[3] = {x[0] + s[0], x[1] + s[1], x[2] + s[2]};
            const Derivatives<double> Dt = derivatives(el, t[0], t[1], t[2]);
            const double rt = residual_of(Dt);
            if (!(rt < r)) break;
            x[0] = t[0], x[1] = t[1], x[2] = t[2];
            r = rt;
            D = Dt;
        }
        res[j] = r;
    }
}

// Newton in long double on the poses q (n, 3), in place, until a step is below 1e-15 (or not finite, or
// above 1e-2, when the pose is left where it is) or `steps` are done. Carries roots that double precision
// leaves stalled near a fold onto the root they belong to.
inline void extended_polish(const Springs& m, double* q, std::size_t n, int steps) {
    const Elements el{&m};
    for (std::size_t j = 0; j < n; ++j) {
        long double x[3] = {q[3 * j], q[3 * j + 1], q[3 * j + 2]};
        for (int it = 0; it < steps; ++it) {
            const Derivatives<long double> D = derivatives<long double>(el, x[0], x[1], x[2]);
            const long double b[3] = {-D.g[0], -D.g[1], -D.g[2]};
            long double s[3];
            solve_sym3(D.h, b, s);
            long double big = 0.0L;
            bool finite = true;
            for (int a = 0; a < 3; ++a) {
                finite = finite && std::isfinite(s[a]);
                big = nmax(big, std::fabs(s[a]));
            }
            const bool ok = finite && big < 1e-2L;
            if (ok)
                for (int a = 0; a < 3; ++a) x[a] += s[a];
            if (!ok || big < 1e-15L) break;
        }
        for (int a = 0; a < 3; ++a) q[3 * j + a] = static_cast<double>(x[a]);
    }
}

// The reduced system of the collapse coordinates v = (rho, psi, phi) about spring `leg` (see
// mechsyn.statics.collapse): residual F (3) and Jacobian J (3 x 3, row-major); `g` (optional) receives the other
// springs' gradient. At rho = 0, F[2] is the other springs' moment about B_i = A_i and J[8] its phi-derivative
// (mechsyn.statics.singular).
inline void collapse_system(const Springs& m, int leg, const double v[3], double F[3], double J[9],
                            double* g = nullptr) {
    const Spring& sp = m.s[leg];
    const double rho = v[0], psi = v[1], phi = v[2];
    const double c = std::cos(phi), s = std::sin(phi);
    const double rx = c * sp.px - s * sp.py, ry = s * sp.px + c * sp.py;  // R(phi) P_i; n3 = (ry, -rx, 1)
    const double ce = std::cos(psi), se = std::sin(psi);
    const double x = sp.ax + rho * ce - rx, y = sp.ay + rho * se - ry;
    Elements el{&m};
    el.exclude = leg;
    const Derivatives<double> D = derivatives(el, x, y, phi);
    const double gx = D.g[0], gy = D.g[1], gp = D.g[2];
    if (g) g[0] = gx, g[1] = gy, g[2] = gp;
    const double hxx = D.h[0], hxy = D.h[1], hxp = D.h[2], hyy = D.h[3], hyp = D.h[4], hpp = D.h[5];
    auto n1 = [&](double a, double b, double) { return ce * a + se * b; };
    auto n2 = [&](double a, double b, double) { return ce * b - se * a; };
    auto n3 = [&](double a, double b, double d) { return ry * a - rx * b + d; };
    const double h1[3] = {hxx * ce + hxy * se, hxy * ce + hyy * se, hxp * ce + hyp * se};  // H m_b, m = (n1, rho n2, n3)
    const double h2[3] = {hxy * ce - hxx * se, hyy * ce - hxy * se, hyp * ce - hxp * se};
    const double h3[3] = {hxx * ry - hxy * rx + hxp, hxy * ry - hyy * rx + hyp, hxp * ry - hyp * rx + hpp};
    const double g1 = n1(gx, gy, gp), g2 = n2(gx, gy, gp);
    F[0] = g1 + sp.k * (rho - sp.L);
    F[1] = g2;
    F[2] = n3(gx, gy, gp);
    J[0] = n1(h1[0], h1[1], h1[2]) + sp.k;
    J[1] = rho * n1(h2[0], h2[1], h2[2]) + g2;
    J[2] = n1(h3[0], h3[1], h3[2]);
    J[3] = n2(h1[0], h1[1], h1[2]);
    J[4] = rho * n2(h2[0], h2[1], h2[2]) - g1;
    J[5] = n2(h3[0], h3[1], h3[2]);
    J[6] = n3(h1[0], h1[1], h1[2]);
    J[7] = rho * n3(h2[0], h2[1], h2[2]);
    J[8] = n3(h3[0], h3[1], h3[2]) + gx * rx + gy * ry;
}

// The other springs' moment about B_leg = A_leg at angle phi (h), its phi-derivative (dh) and their force
// F = -grad_t on the collapse curve of spring leg (mechsyn.statics.singular).
inline void collapse_moment(const Springs& m, int leg, double phi, double& h, double& dh, double F[2]) {
    const double v[3] = {0.0, 0.0, phi};
    double Fs[3], J[9], g[3];
    collapse_system(m, leg, v, Fs, J, g);
    h = Fs[2], dh = J[8], F[0] = -g[0], F[1] = -g[1];
}

struct SingularRoot {
    int leg;
    double phi, h, F[2];
    int slope;  // sign of dh/dphi across the bracket
};

// The roots of the moment h(phi) on the three collapse curves: h sampled at `samples` angles offset by an
// irrational fraction of a step (a root at a symmetric angle never sits on a sample), every sign change refined
// by bracketed Newton steps on dh/dphi (a bisection step whenever Newton would leave the bracket) until a step
// is at most 2 ulp, the bracket 4 ulp wide, or h = 0. Roots where another spring collapses too (h not finite)
// are left out.
inline std::vector<SingularRoot> singular_roots(const Springs& m, int samples) {
    constexpr double pi = 3.141592653589793, two_pi = 6.283185307179586;
    std::vector<double> phi(samples + 1);
    for (int k = 0; k <= samples; ++k) phi[k] = -pi + (static_cast<double>(k) + 0.381966011250105) * two_pi / samples;
    std::vector<SingularRoot> out;
    auto sgn = [](double v) { return (v > 0) - (v < 0); };
    for (int leg = 0; leg < 3; ++leg) {
        std::vector<double> h(samples + 1);
        for (int k = 0; k <= samples; ++k) {
            double dh, F[2];
            collapse_moment(m, leg, phi[k], h[k], dh, F);
        }
        for (int k = 0; k < samples; ++k) {
            const double h0 = h[k], h1 = h[k + 1];
            if (!(h0 * h1 < 0 || h0 == 0)) continue;
            double root = phi[k];
            const bool exact = h0 == 0;
            if (!exact) {
                double a = phi[k], b = phi[k + 1], fa = h0, x = 0.5 * (a + b);
                for (int it = 0; it < 60; ++it) {
                    double fx, dfx, F[2];
                    collapse_moment(m, leg, x, fx, dfx, F);
                    if (sgn(fx) == sgn(fa)) a = x, fa = fx;
                    else b = x;
                    const double xn = x - fx / dfx;
                    const double big = std::max(std::fabs(a), std::fabs(b));
                    const double spacing = std::nextafter(big, std::numeric_limits<double>::infinity()) - big;
                    const bool done = fx == 0 || std::fabs(xn - x) <= 2 * spacing || b - a <= 4 * spacing;
                    if (done) break;
                    x = (xn >= a && xn <= b) ? xn : 0.5 * (a + b);
                }
                root = x;
            }
            const double prev = h[(k - 1 + samples) % samples];  // periodic: sample `samples` is sample 0's angle
            SingularRoot r{leg, root, 0.0, {0.0, 0.0}, sgn(exact ? h1 - prev : h1 - h0)};
            double dh;
            collapse_moment(m, leg, root, r.h, dh, r.F);
            if (std::isfinite(r.h) && std::isfinite(r.F[0]) && std::isfinite(r.F[1])) out.push_back(r);
        }
    }
    return out;
}

// J dv = -F for a general 3x3 J by the adjugate; returns det J.
inline double solve3(const double J[9], const double F[3], double dv[3]) {
    const double a = J[0], b = J[1], c = J[2], d = J[3], e = J[4], f = J[5], g = J[6], h = J[7], i = J[8];
    const double A = e * i - f * h, B = f * g - d * i, C = d * h - e * g;
    const double det = a * A + b * B + c * C;
    const double r0 = -F[0], r1 = -F[1], r2 = -F[2];
    dv[0] = (A * r0 + (c * h - b * i) * r1 + (b * f - c * e) * r2) / det;
    dv[1] = (B * r0 + (a * i - c * g) * r1 + (c * d - a * f) * r2) / det;
    dv[2] = (C * r0 + (b * g - a * h) * r1 + (a * e - b * d) * r2) / det;
    return det;
}

// Newton on the reduced systems from starts v0 (n, 3) about the springs legs (n,): converged ones (every
// |F| below tol) write v (n, 3) and set done. Steps capped at a quarter of the largest free length in rho and
// 0.3 rad in the angles; a start leaving |rho| < 4 (region radii) or meeting a singular Jacobian is dropped.
inline void collapse_newton(const Springs& m, const std::int64_t* legs, const double* v0, std::size_t n, int maxit,
                            double tol, double* v, std::uint8_t* done) {
    const double L_max = std::max(std::max(m.s[0].L, m.s[1].L), m.s[2].L);
    for (std::size_t j = 0; j < n; ++j) {
        double cur[3] = {v0[3 * j], v0[3 * j + 1], v0[3 * j + 2]};
        for (int a = 0; a < 3; ++a) v[3 * j + a] = cur[a];
        done[j] = 0;
        const int leg = static_cast<int>(legs[j]);
        for (int it = 0; it < maxit; ++it) {
            double F[3], J[9], dv[3];
            collapse_system(m, leg, cur, F, J);
            const double det = solve3(J, F, dv);
            const double Fmax = nmax(nmax(std::fabs(F[0]), std::fabs(F[1])), std::fabs(F[2]));
            const bool ok = std::isfinite(Fmax + det) && std::fabs(det) > 1e-300;
            if (ok && Fmax < tol) {
                for (int a = 0; a < 3; ++a) v[3 * j + a] = cur[a];
                done[j] = 1;
                break;
            }
            const double f = nmin(1.0, nmin(0.25 * L_max / nmax(std::fabs(dv[0]), 1e-300),
                                            0.3 / nmax(nmax(std::fabs(dv[1]), std::fabs(dv[2])), 1e-300)));
            for (int a = 0; a < 3; ++a) cur[a] += dv[a] * f;
            if (!(ok && std::fabs(cur[0]) < 4.0)) break;
        }
    }
}

}  // namespace mechsyn
