// Equations of motion of the spring 3-RPR platform and the computed-torque law, for one state (double).
//
// M(q) q'' + C(q, q') = Q(q, q') with Q = -grad (V_springs + V_torques) + damping: the generalised forces are
// the gradient of the potential's elements (potential.hpp; a torque tau_i at base joint i is the element
// -tau_i theta_i), and viscous damping along each spring, -c_i l_i' dl_i/dq. With s = R(phi) c (c the COM in
// the platform frame), M^-1 is closed-form: phi'' = (F_phi + s_y F_x - s_x F_y) / I, x'' = F_x / m + s_y phi'',
// y'' = F_y / m - s_x phi'', F = Q - C, C = -m phi'^2 (s_x, s_y, 0). Derivation: docs/theory/dynamics.md.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "potential.hpp"

namespace mechsyn {

// Inertia of the platform and the springs' damping: packed by Python as (m, I, c_x, c_y, c_1, c_2, c_3).
struct Body {
    double m, I, cx, cy, damping[3];
    static Body from(const double* v) { return Body{v[0], v[1], v[2], v[3], {v[4], v[5], v[6]}}; }
};

// q'' and the power of damping and actuators at state (q, qd) under base-joint torques u (N m).
struct Motion {
    double qdd[3];
    double power;
};

// Generalised forces F = Q - C (N, N, N m) and the power of damping and actuators.
inline void forces(const Springs& m, const Body& b, const double q[3], const double qd[3], const double u[3],
                   double F[3], double& power) {
    const double c = std::cos(q[2]), s = std::sin(q[2]);
    Elements el{&m};
    Derivatives<double> D;
    accumulate(el, q[0], q[1], c, s, D);
    F[0] = -D.g[0], F[1] = -D.g[1], F[2] = -D.g[2];
    power = 0.0;
    for (int i = 0; i < 3; ++i) {
        if (b.damping[i] == 0.0 && u[i] == 0.0) continue;  // nothing more from this leg than its spring
        const SpringGeometry<double> G = spring_geometry(m.s[i], q[0], q[1], c, s);
        if (b.damping[i] != 0.0) {  // -c l' dl/dq, dl/dq = [u ; r x u]
            const double ux = G.dx / G.l, uy = G.dy / G.l, gp = G.rx * uy - G.ry * ux;
            const double ldot = ux * qd[0] + uy * qd[1] + gp * qd[2];
            const double fd = -b.damping[i] * ldot;
            F[0] += fd * ux, F[1] += fd * uy, F[2] += fd * gp;
            power += fd * ldot;
        }
        if (u[i] != 0.0) {  // the torque element -u_i theta_i: its force u_i grad theta_i
            double theta, g[3], h[6];
            leg_angle_terms(G, theta, g, h);
            F[0] += u[i] * g[0], F[1] += u[i] * g[1], F[2] += u[i] * g[2];
            power += u[i] * (g[0] * qd[0] + g[1] * qd[1] + g[2] * qd[2]);
        }
    }
    const double sx = c * b.cx - s * b.cy, sy = s * b.cx + c * b.cy, w2 = qd[2] * qd[2];
    F[0] += b.m * w2 * sx;  // - C
    F[1] += b.m * w2 * sy;
}

// M^-1 f in closed form at angle phi
inline void solve_mass(const Body& b, double c, double s, const double f[3], double out[3]) {
    const double sx = c * b.cx - s * b.cy, sy = s * b.cx + c * b.cy;
    const double alpha = (f[2] + sy * f[0] - sx * f[1]) / b.I;
    out[0] = f[0] / b.m + sy * alpha;
    out[1] = f[1] / b.m - sx * alpha;
    out[2] = alpha;
}

inline Motion motion(const Springs& m, const Body& b, const double q[3], const double qd[3], const double u[3]) {
    Motion out;
    double F[3];
    forces(m, b, q, qd, u, F, out.power);
    solve_mass(b, std::cos(q[2]), std::sin(q[2]), F, out.qdd);
    return out;
}

// Classical Runge-Kutta (RK4) over one multiple-shooting segment from state x = (q, q') (6), `sub` steps of
// h / sub, the torque at base joint `leg` ramping linearly from ua to ub over the segment (the others zero).
inline void rk4_segment(const Springs& m, const Body& b, double x[6], int leg, double ua, double ub, double h, int sub) {
    const double dt = h / sub;
    double u[3] = {0.0, 0.0, 0.0};
    auto f = [&](double s, const double* q, const double* v, double* dq, double* dv) {
        u[leg] = ua + (ub - ua) * s;
        const Motion M = motion(m, b, q, v, u);
        for (int a = 0; a < 3; ++a) dq[a] = v[a], dv[a] = M.qdd[a];
    };
    double* q = x;
    double* v = x + 3;
    for (int k = 0; k < sub; ++k) {
        const double s0 = static_cast<double>(k) / sub, s1 = static_cast<double>(k + 1) / sub, sm = (s0 + s1) / 2;
        double k1q[3], k1v[3], k2q[3], k2v[3], k3q[3], k3v[3], k4q[3], k4v[3], tq[3], tv[3];
        f(s0, q, v, k1q, k1v);
        for (int a = 0; a < 3; ++a) tq[a] = q[a] + dt / 2 * k1q[a], tv[a] = v[a] + dt / 2 * k1v[a];
        f(sm, tq, tv, k2q, k2v);
        for (int a = 0; a < 3; ++a) tq[a] = q[a] + dt / 2 * k2q[a], tv[a] = v[a] + dt / 2 * k2v[a];
        f(sm, tq, tv, k3q, k3v);
        for (int a = 0; a < 3; ++a) tq[a] = q[a] + dt * k3q[a], tv[a] = v[a] + dt * k3v[a];
        f(s1, tq, tv, k4q, k4v);
        for (int a = 0; a < 3; ++a) {
            q[a] = q[a] + dt / 6 * (k1q[a] + 2 * k2q[a] + 2 * k3q[a] + k4q[a]);
            v[a] = v[a] + dt / 6 * (k1v[a] + 2 * k2v[a] + 2 * k3v[a] + k4v[a]);
        }
    }
}

// Torques at A1..A3 over time: constant, or a table (times, torques) linearly interpolated and held constant
// outside its span (as numpy.interp).
struct TorqueProfile {
    std::vector<double> times, values;  // values row-major (m, 3)
    void at(double t, double u[3]) const {
        const std::size_t m = times.size();
        if (m == 1 || t <= times[0]) {
            for (int a = 0; a < 3; ++a) u[a] = values[a];
            return;
        }
        if (t >= times[m - 1]) {
            for (int a = 0; a < 3; ++a) u[a] = values[3 * (m - 1) + a];
            return;
        }
        const std::size_t j = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
        for (int a = 0; a < 3; ++a) {
            const double slope = (values[3 * (j + 1) + a] - values[3 * j + a]) / (times[j + 1] - times[j]);
            u[a] = slope * (t - times[j]) + values[3 * j + a];
        }
    }
};

// The shortest spring length at pose q (m)
inline double shortest_spring(const Springs& m, const double q[3]) {
    const double c = std::cos(q[2]), s = std::sin(q[2]);
    double l = std::numeric_limits<double>::infinity();
    for (int i = 0; i < 3; ++i) l = std::min(l, spring_geometry(m.s[i], q[0], q[1], c, s).l);
    return l;
}

struct SingularDecoupling : std::runtime_error {
    using std::runtime_error::runtime_error;
};

// p x p (p <= 3) solve with the decoupling matrix's condition check (2-norm, or for p = 3 the Frobenius
// condition number, which bounds it from above): SingularDecoupling above 1e12.
inline void solve_small(int p, const double A[3][3], const double bvec[3], double x[3]) {
    if (p == 1) {
        if (A[0][0] == 0.0 || !std::isfinite(A[0][0])) throw SingularDecoupling("singular");
        x[0] = bvec[0] / A[0][0];
        return;
    }
    if (p == 2) {
        const double a = A[0][0], bb = A[0][1], c = A[1][0], d = A[1][1];
        const double det = a * d - bb * c;
        const double fro2 = a * a + bb * bb + c * c + d * d;  // sigma1^2 + sigma2^2; det = sigma1 sigma2
        const double disc = std::sqrt(std::max(fro2 * fro2 - 4 * det * det, 0.0));
        const double s2min = 0.5 * (fro2 - disc);
        if (det == 0.0 || s2min <= 0.0 || std::sqrt(std::max(0.5 * (fro2 + disc), 0.0) / s2min) > 1e12)
            throw SingularDecoupling("singular");
        x[0] = (bvec[0] * d - bb * bvec[1]) / det;
        x[1] = (a * bvec[1] - c * bvec[0]) / det;
        return;
    }
    const double a = A[0][0], bb = A[0][1], c = A[0][2], d = A[1][0], e = A[1][1], f = A[1][2], g = A[2][0],
                 h = A[2][1], i = A[2][2];
    const double co[3][3] = {{e * i - f * h, c * h - bb * i, bb * f - c * e},
                             {f * g - d * i, a * i - c * g, c * d - a * f},
                             {d * h - e * g, bb * g - a * h, a * e - bb * d}};  // adjugate
    const double det = a * co[0][0] + bb * co[1][0] + c * co[2][0];
    if (det == 0.0 || !std::isfinite(det)) throw SingularDecoupling("singular");
    double fro = 0.0, fro_inv = 0.0;
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k) fro += A[r][k] * A[r][k], fro_inv += co[r][k] * co[r][k];
    if (std::sqrt(fro) * (std::sqrt(fro_inv) / std::fabs(det)) > 1e12) throw SingularDecoupling("singular");
    for (int r = 0; r < 3; ++r) x[r] = (co[r][0] * bvec[0] + co[r][1] * bvec[1] + co[r][2] * bvec[2]) / det;
}

// Computed-torque (input-output linearising) control of p outputs with p actuators along a quintic from y0 to
// y0 + dy (mechsyn.dynamics.control): outputs "pose" (x, y, phi), "origin" (x, y), "com" (the COM) or
// "theta" (the actuated legs' angles).
struct ComputedTorque {
    Springs m;
    Body b;
    int kind;  // 0 pose, 1 origin, 2 com, 3 theta
    int p;
    int legs[3];
    double y0[3], dy[3];
    bool angular[3];
    double duration, kp, kd;

    // (u (p), q'' (3)) at time t and state (q, qd)
    void operator()(double t, const double q[3], const double qd[3], double u[3], double qdd[3]) const {
        const double x = q[0], y = q[1], phi = q[2], vx = qd[0], vy = qd[1], w = qd[2];
        const double c = std::cos(phi), s = std::sin(phi);
        const double sx = c * b.cx - s * b.cy, sy = s * b.cx + c * b.cy;
        const double zero[3] = {0.0, 0.0, 0.0};
        double F[3], power;
        forces(m, b, q, qd, zero, F, power);
        double a[3], H[3][3], B[3][3];
        solve_mass(b, c, s, F, a);
        SpringGeometry<double> G[3];
        for (int i = 0; i < 3; ++i) {
            G[i] = spring_geometry(m.s[i], x, y, c, s);
            double theta, h6[6];
            leg_angle_terms(G[i], theta, H[i], h6);  // the generalised force of a unit torque at A_i
        }
        for (int k = 0; k < p; ++k) solve_mass(b, c, s, H[legs[k]], B[k]);  // M^-1 H columns of the actuated legs
        double yv[3], Dh[3][3], kap[3];
        if (kind == 0) {
            const double v[3] = {x, y, phi};
            for (int r = 0; r < 3; ++r) {
                yv[r] = v[r], kap[r] = 0.0;
                for (int k = 0; k < 3; ++k) Dh[r][k] = r == k ? 1.0 : 0.0;
            }
        } else if (kind == 1) {
            yv[0] = x, yv[1] = y, kap[0] = kap[1] = 0.0;
            const double D[2][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}};
            for (int r = 0; r < 2; ++r)
                for (int k = 0; k < 3; ++k) Dh[r][k] = D[r][k];
        } else if (kind == 2) {
            yv[0] = x + sx, yv[1] = y + sy;
            const double D[2][3] = {{1.0, 0.0, -sy}, {0.0, 1.0, sx}};
            for (int r = 0; r < 2; ++r)
                for (int k = 0; k < 3; ++k) Dh[r][k] = D[r][k];
            kap[0] = -w * w * sx, kap[1] = -w * w * sy;
        } else {
            for (int r = 0; r < p; ++r) {
                const SpringGeometry<double>& g = G[legs[r]];
                const double l2 = g.l * g.l;
                const double ddx = vx - w * g.ry, ddy = vy + w * g.rx;
                const double a0x = -w * w * g.rx, a0y = -w * w * g.ry;
                yv[r] = std::atan2(g.dy, g.dx);
                for (int k = 0; k < 3; ++k) Dh[r][k] = H[legs[r]][k];
                kap[r] = (g.dx * a0y - g.dy * a0x) / l2 - 2 * (g.dx * ddy - g.dy * ddx) * (g.dx * ddx + g.dy * ddy) / (l2 * l2);
            }
        }
        const double uu = std::min(std::max(t / duration, 0.0), 1.0);
        const double sv = uu * uu * uu * (10 - 15 * uu + 6 * uu * uu);
        const double ds = 30 * uu * uu * (1 - uu) * (1 - uu) / duration;
        const double dds = 60 * uu * (1 - uu) * (1 - 2 * uu) / (duration * duration);
        constexpr double pi = 3.141592653589793, two_pi = 6.283185307179586;
        double rhs[3], L[3][3];
        for (int r = 0; r < p; ++r) {
            const double* dh = Dh[r];
            double e = y0[r] + sv * dy[r] - yv[r];
            if (angular[r]) e = std::fmod(std::fmod(e + pi, two_pi) + two_pi, two_pi) - pi;
            const double vel = dh[0] * vx + dh[1] * vy + dh[2] * w;
            const double v = dds * dy[r] + kd * (ds * dy[r] - vel) + kp * e;
            rhs[r] = v - (dh[0] * a[0] + dh[1] * a[1] + dh[2] * a[2]) - kap[r];
            for (int k = 0; k < p; ++k) L[r][k] = dh[0] * B[k][0] + dh[1] * B[k][1] + dh[2] * B[k][2];
        }
        solve_small(p, L, rhs, u);
        for (int j = 0; j < 3; ++j) {
            qdd[j] = a[j];
            for (int k = 0; k < p; ++k) qdd[j] += B[k][j] * u[k];
        }
    }
};

}  // namespace mechsyn
