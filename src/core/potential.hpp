// The potential of the spring 3-RPR platform as a sum of elements, one template over the scalar type.
//
// Pose q = (x, y, phi); B_i = t + r_i, r_i = R(phi) P_i; d_i = B_i - A_i, l_i = |d_i|, u_i = d_i / l_i.
// Elements add (V, grad V, hess V) at a pose; derivations in docs/theory/potential.md:
//   spring i (stiffness k, free length L):  V = k (l - L)^2 / 2,
//     grad = k e [u ; r x u],  hess = k (g g^T + e/l w w^T) - k e (u . r) E_phiphi,  w = [n ; n . perp(r)],
//     n = perp(u), e = l - L;
//   torque tau at base joint i (about +z, on the leg's absolute angle theta = atan2(d_y, d_x)):  V = -tau theta;
//   a constant load (force F at the platform point c, moment M):  V = -F . (t + R c) - M phi,
//     grad = -[F ; F . perp(R c) + M],  hess = (F . R c) E_phiphi.
// The scalar type T is double (the search), long double (the extended polish) or Interval (the certificate:
// each operation outward-rounded, so the result encloses the exact value over a box).
// The order of the floating-point operations is part of the contract: the double instantiation gives the
// same bits as the numpy oracle in tests/oracles, which evaluates the same expressions in the same order.
#pragma once

#include <cmath>
#include <type_traits>

#include "interval.hpp"

namespace mechsyn {

// One spring: base anchor A (world), platform anchor P (platform frame), stiffness k (N/m), free length L (m).
struct Spring {
    double ax, ay, px, py, k, L;
};

// Constant loads on the platform: two forces (fx, fy) (N, world frame), each at its platform point (cx, cy) (m,
// platform frame) -- a payload's, and gravity's m g at the COM -- and a moment mz (N m, about +z).
struct Load {
    double fx[2] = {0.0, 0.0}, fy[2] = {0.0, 0.0}, cx[2] = {0.0, 0.0}, cy[2] = {0.0, 0.0}, mz = 0.0;
    bool active() const { return fx[0] != 0.0 || fy[0] != 0.0 || fx[1] != 0.0 || fy[1] != 0.0 || mz != 0.0; }
};

// Three springs and the loads, packed by Python as a (10, 3) array: rows ax, ay, px, py, k, L (a column per
// spring), then (fx0, fy0, mz), (cx0, cy0, 0), (fx1, fy1, 0), (cx1, cy1, 0).
constexpr int PACKED_ROWS = 10;
constexpr int PACKED_SIZE = 3 * PACKED_ROWS;

struct Springs {
    Spring s[3];
    Load load;
    static Springs from_rows(const double* rows) {
        Springs m{};
        for (int i = 0; i < 3; ++i)
            m.s[i] = {rows[i], rows[3 + i], rows[6 + i], rows[9 + i], rows[12 + i], rows[15 + i]};
        for (int f = 0; f < 2; ++f) {
            const double* r = rows + 18 + 6 * f;
            m.load.fx[f] = r[0], m.load.fy[f] = r[1], m.load.cx[f] = r[3], m.load.cy[f] = r[4];
        }
        m.load.mz = rows[20];
        return m;
    }
};

// V, grad V (x, y, phi) and the upper triangle of hess V (xx, xy, xp, yy, yp, pp).
template <class T>
struct Derivatives {
    T V{0.0}, g[3]{T(0.0), T(0.0), T(0.0)}, h[6]{T(0.0), T(0.0), T(0.0), T(0.0), T(0.0), T(0.0)};
};

// Geometry of one spring at a pose (cos phi, sin phi given).
template <class T>
struct SpringGeometry {
    T rx, ry, dx, dy, l;
};

template <class T>
inline SpringGeometry<T> spring_geometry(const Spring& sp, const T& x, const T& y, const T& c, const T& s) {
    using std::sqrt;
    SpringGeometry<T> G;
    G.rx = c * T(sp.px) - s * T(sp.py);
    G.ry = s * T(sp.px) + c * T(sp.py);
    G.dx = x + G.rx - T(sp.ax);
    G.dy = y + G.ry - T(sp.ay);
    G.l = sqrt(sqr(G.dx) + sqr(G.dy));
    return G;
}

// Spring element: its terms of (2 V, grad V, hess V): kee = k e^2.
template <class T>
inline void spring_terms(const Spring& sp, const SpringGeometry<T>& G, T& kee, T g[3], T h[6]) {
    const T k(sp.k);
    const T ux = clip_unit(G.dx / G.l), uy = clip_unit(G.dy / G.l);
    const T e = G.l - T(sp.L);
    const T ke = k * e;
    const T kel = ke / G.l;
    const T gp = G.rx * uy - G.ry * ux;  // r x u
    const T ur = ux * G.rx + uy * G.ry;  // u . r
    kee = k * (e * e);
    g[0] = ke * ux;
    g[1] = ke * uy;
    g[2] = ke * gp;
    const T kux = k * ux, kuy = k * uy, kgp = k * gp;
    const T kelx = kel * ux, kely = kel * uy, kelr = kel * ur;
    h[0] = kux * ux + kely * uy;
    h[1] = kux * uy - kelx * uy;
    h[2] = kux * gp - kely * ur;
    h[3] = kuy * uy + kelx * ux;
    h[4] = kuy * gp + kelx * ur;
    h[5] = (kgp * gp + kelr * ur) - ke * ur;
}

// Length derivatives of one spring: dl = [u ; r x u] and the upper triangle of
// d2l = w w^T / l - (u . r) E_phiphi, w = [n ; n . perp(r)], n = perp(u) (the synthesis's linear structure:
// hess V = sum k (dl dl^T + e d2l)).
template <class T>
inline void length_terms(const SpringGeometry<T>& G, T dl[3], T d2l[6]) {
    const T ux = G.dx / G.l, uy = G.dy / G.l;
    const T nx = -uy, ny = ux;
    const T w[3] = {nx, ny, nx * (-G.ry) + ny * G.rx};
    dl[0] = ux, dl[1] = uy, dl[2] = G.rx * uy - G.ry * ux;
    const int A[6] = {0, 0, 0, 1, 1, 2}, B[6] = {0, 1, 2, 1, 2, 2};
    for (int p = 0; p < 6; ++p) d2l[p] = w[A[p]] * w[B[p]] / G.l;
    d2l[5] = d2l[5] - (ux * G.rx + uy * G.ry);
}

// Leg angle theta = atan2(d_y, d_x) with its gradient and the upper triangle of its Hessian (double only:
// atan2 has no interval form here). w = [n ; n . perp(r)], b = [u ; u . perp(r)], n = perp(u):
//   grad theta = w / l,  hess theta = -(w b^T + b w^T) / l^2 - (n . r) / l E_phiphi.
template <class T>
inline void leg_angle_terms(const SpringGeometry<T>& G, T& theta, T g[3], T h[6]) {
    using std::atan2;
    const T ux = G.dx / G.l, uy = G.dy / G.l;
    const T nx = -uy, ny = ux;
    const T w[3] = {nx, ny, nx * (-G.ry) + ny * G.rx};
    const T b[3] = {ux, uy, ux * (-G.ry) + uy * G.rx};
    const T l2 = G.l * G.l;
    theta = atan2(G.dy, G.dx);
    for (int a = 0; a < 3; ++a) g[a] = w[a] / G.l;
    const int A[6] = {0, 0, 0, 1, 1, 2}, B[6] = {0, 1, 2, 1, 2, 2};
    for (int p = 0; p < 6; ++p) h[p] = -(w[A[p]] * b[B[p]] + b[A[p]] * w[B[p]]) / l2;
    h[5] = h[5] - (nx * G.rx + ny * G.ry) / G.l;
}

// The world-frame arm R(phi) c = (rcx, rcy) of load force f, its point c in the platform frame (cos phi c, sin s).
template <class T>
inline void load_arm(const Load& ld, int f, const T& c, const T& s, T& rcx, T& rcy) {
    rcx = c * T(ld.cx[f]) - s * T(ld.cy[f]);
    rcy = s * T(ld.cx[f]) + c * T(ld.cy[f]);
}

// Calls visit(Fx, Fy, rcx, rcy) for each load force that is not zero, with its world-frame arm R(phi) c
// (`load_arm`): the one loop over the load forces of the potential, its derivatives and the certificate's.
template <class T, class Visit>
inline void for_each_load_force(const Load& ld, const T& c, const T& s, Visit&& visit) {
    for (int f = 0; f < 2; ++f) {
        if (ld.fx[f] == 0.0 && ld.fy[f] == 0.0) continue;
        T rcx, rcy;
        load_arm(ld, f, c, s, rcx, rcy);
        visit(T(ld.fx[f]), T(ld.fy[f]), rcx, rcy);
    }
}

// The loads' terms added to grad V (3) and the upper triangle of hess V (6): each force F at its point c gives
// -[F ; F . perp(R c)] and F . R c in the (phi, phi) entry, the moment M gives -M (the certificate takes them
// over a box too).
template <class T>
inline void add_load_derivatives(const Load& ld, const T& c, const T& s, T g[3], T h[6]) {
    for_each_load_force(ld, c, s, [&](const T& fx, const T& fy, const T& rcx, const T& rcy) {
        g[0] -= fx;
        g[1] -= fy;
        g[2] -= fy * rcx - fx * rcy;
        h[5] += fx * rcx + fy * rcy;
    });
    g[2] -= T(ld.mz);
}

// The elements of one potential: three springs (one may be left out: `exclude` in 0..2, -1 for none), and
// optionally a torque `tau` (N m) at base joint `torque_leg`.
struct Elements {
    const Springs* springs;
    int exclude = -1;
    int torque_leg = -1;
    double tau = 0.0;
};

// Sum of the elements' (V, grad V, hess V) at pose (x, y, phi). Springs in order 0, 1, 2, each sum
// ((s0 + s1) + s2); V = (sum k e^2) / 2. Not finite where a spring length is zero.
template <class T>
inline void accumulate(const Elements& el, const T& x, const T& y, const T& c, const T& s, Derivatives<T>& D) {
    T kee_sum(0.0);
    for (int i = 0; i < 3; ++i) {
        if (i == el.exclude) continue;
        const SpringGeometry<T> G = spring_geometry(el.springs->s[i], x, y, c, s);
        T kee, g[3], h[6];
        spring_terms(el.springs->s[i], G, kee, g, h);
        kee_sum += kee;
        for (int a = 0; a < 3; ++a) D.g[a] += g[a];
        for (int p = 0; p < 6; ++p) D.h[p] += h[p];
    }
    D.V = T(0.5) * kee_sum;
    const Load& ld = el.springs->load;
    if (ld.active()) {  // each force's -F . (t + R c) (the moment's -M phi is added by `derivatives`, which knows phi)
        for_each_load_force(ld, c, s, [&](const T& fx, const T& fy, const T& rcx, const T& rcy) {
            D.V -= fx * (x + rcx) + fy * (y + rcy);
        });
        add_load_derivatives(ld, c, s, D.g, D.h);
    }
}

// The torque element added to D (double, long double).
template <class T>
inline void add_torque(const Elements& el, const T& x, const T& y, const T& c, const T& s, Derivatives<T>& D) {
    if (el.torque_leg < 0) return;
    const SpringGeometry<T> G = spring_geometry(el.springs->s[el.torque_leg], x, y, c, s);
    T theta, g[3], h[6];
    leg_angle_terms(G, theta, g, h);
    const T tau(el.tau);
    D.V -= tau * theta;
    for (int a = 0; a < 3; ++a) D.g[a] -= tau * g[a];
    for (int p = 0; p < 6; ++p) D.h[p] -= tau * h[p];
}

template <class T>
inline Derivatives<T> derivatives(const Elements& el, const T& x, const T& y, const T& phi) {
    using std::cos;
    using std::sin;
    Derivatives<T> D;
    const T c = cos(phi), s = sin(phi);
    accumulate(el, x, y, c, s, D);
    if (el.springs->load.mz != 0.0) D.V -= T(el.springs->load.mz) * phi;
    if constexpr (!std::is_same_v<T, Interval>) add_torque(el, x, y, c, s, D);
    return D;
}

// Solve H s = b for a symmetric 3x3 H (upper triangle h) by the adjugate; returns det H.
template <class T>
inline T solve_sym3(const T h[6], const T b[3], T s[3]) {
    const T c00 = h[3] * h[5] - h[4] * h[4];
    const T c01 = h[2] * h[4] - h[1] * h[5];
    const T c02 = h[1] * h[4] - h[2] * h[3];
    const T c11 = h[0] * h[5] - h[2] * h[2];
    const T c12 = h[2] * h[1] - h[0] * h[4];
    const T c22 = h[0] * h[3] - h[1] * h[1];
    const T det = h[0] * c00 + h[1] * c01 + h[2] * c02;
    s[0] = (c00 * b[0] + c01 * b[1] + c02 * b[2]) / det;
    s[1] = (c01 * b[0] + c11 * b[1] + c12 * b[2]) / det;
    s[2] = (c02 * b[0] + c12 * b[1] + c22 * b[2]) / det;
    return det;
}

}  // namespace mechsyn
