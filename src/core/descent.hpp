// The gradient flow q' = -grad V(q) of the spring platform, from q0 until max |grad V| falls below `stop`: the
// steepest-descent paths of the energy landscape (docs/theory/barriers.md).
//
// The flow is stiff (an explicit Runge-Kutta method takes millions of steps), so it is integrated by the
// Rosenbrock method ode23s (Shampine and Reichelt, "The MATLAB ODE suite", SIAM J. Sci. Comput. 18, 1997):
// L-stable, order 2 with an order-3 error estimate, its Jacobian -hess V exact from the potential. For this
// autonomous flow, with W = I + h d hess V (symmetric) and F = -grad V:
//   k1 = W^-1 F(y),  F1 = F(y + h k1 / 2),  k2 = W^-1 (F1 - k1) + k1,  y' = y + h k2,
//   k3 = W^-1 (F(y') - e32 (k2 - F1) - 2 (k1 - F(y))),  error = h (k1 - 2 k2 + k3) / 6,
// d = 1 / (2 + sqrt 2), e32 = 6 + sqrt 2. The step is accepted when the RMS of error / (atol + rtol |y|) is at
// most 1 and resized by 0.9 (1 / err)^(1/3) within [0.2, 5]. In the core because scipy's LSODA spent its time
// in per-step Python (a synthesis runs hundreds of descents).
#pragma once

#include <algorithm>
#include <cmath>
#include <vector>

#include "potential.hpp"

namespace mechsyn {

// rest: max |grad V| < stop; time: the flow time ran out; undefined: the flow left the potential's domain (a
// spring through zero length) or the step fell below round-off; budget: max_steps accepted steps
enum class DescentStatus { rest = 1, time = 0, undefined = -1, budget = -2 };

struct DescentResult {
    std::vector<double> t, path;  // the flow times and poses (3 per point) of the accepted steps, q0 at t = 0 first
    DescentStatus status = DescentStatus::time;
    long evaluations = 0;
};

namespace detail {

inline bool finite3(const double v[3]) { return std::isfinite(v[0]) && std::isfinite(v[1]) && std::isfinite(v[2]); }

inline double max_abs3(const double v[3]) { return std::max({std::fabs(v[0]), std::fabs(v[1]), std::fabs(v[2])}); }

}  // namespace detail

inline DescentResult descend(const Elements& el, const double q0[3], double rtol, double atol, double stop,
                             double max_time, long max_steps) {
    const double d = 1.0 / (2.0 + std::sqrt(2.0)), e32 = 6.0 + std::sqrt(2.0);
    DescentResult r;
    double y[3] = {q0[0], q0[1], q0[2]};
    r.path.assign(y, y + 3);
    r.t.push_back(0.0);
    Derivatives<double> D = derivatives(el, y[0], y[1], y[2]);
    r.evaluations = 1;
    double F0[3] = {-D.g[0], -D.g[1], -D.g[2]};
    if (!detail::finite3(F0)) {
        r.status = DescentStatus::undefined;
        return r;
    }
    if (detail::max_abs3(F0) < stop) {
        r.status = DescentStatus::rest;
        return r;
    }
    // the first step: 1 % of |y| / |F| in the error's scaled norm (scipy's first guess), at most the time span
    double d0 = 0.0, d1 = 0.0;
    for (int a = 0; a < 3; ++a) {
        const double sc = atol + rtol * std::fabs(y[a]);
        d0 += (y[a] / sc) * (y[a] / sc), d1 += (F0[a] / sc) * (F0[a] / sc);
    }
    double h = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 : 0.01 * std::sqrt(d0 / d1);
    double t = 0.0;
    long accepted = 0;
    while (true) {
        if (t >= max_time) {
            r.status = DescentStatus::time;
            return r;
        }
        if (accepted >= max_steps) {
            r.status = DescentStatus::budget;
            return r;
        }
        h = std::min(h, max_time - t);
        if (h <= 1e-14 * std::max(1.0, t)) {
            r.status = DescentStatus::undefined;
            return r;
        }
        const double w[6] = {1.0 + h * d * D.h[0], h * d * D.h[1], h * d * D.h[2],
                             1.0 + h * d * D.h[3], h * d * D.h[4], 1.0 + h * d * D.h[5]};
        double k1[3], k2[3], k3[3], b[3], y1[3], yn[3], F1[3], F2[3];
        solve_sym3(w, F0, k1);
        for (int a = 0; a < 3; ++a) y1[a] = y[a] + 0.5 * h * k1[a];
        const Derivatives<double> D1 = derivatives(el, y1[0], y1[1], y1[2]);
        for (int a = 0; a < 3; ++a) F1[a] = -D1.g[a], b[a] = F1[a] - k1[a];
        solve_sym3(w, b, k2);
        for (int a = 0; a < 3; ++a) k2[a] += k1[a], yn[a] = y[a] + h * k2[a];
        const Derivatives<double> D2 = derivatives(el, yn[0], yn[1], yn[2]);
        r.evaluations += 2;
        for (int a = 0; a < 3; ++a) F2[a] = -D2.g[a], b[a] = F2[a] - e32 * (k2[a] - F1[a]) - 2.0 * (k1[a] - F0[a]);
        solve_sym3(w, b, k3);
        double err = 0.0;
        for (int a = 0; a < 3; ++a) {
            const double sc = atol + rtol * std::max(std::fabs(y[a]), std::fabs(yn[a]));
            const double e = h * (k1[a] - 2.0 * k2[a] + k3[a]) / 6.0 / sc;
            err += e * e;
        }
        err = std::sqrt(err / 3.0);
        const bool ok = std::isfinite(err) && detail::finite3(yn) && detail::finite3(F2) && std::isfinite(D2.h[0]) &&
                        std::isfinite(D2.h[3]) && std::isfinite(D2.h[5]);
        if (!ok) {  // outside the domain or a singular W: a shorter step
            h *= 0.25;
            continue;
        }
        if (err > 1.0) {
            h *= std::max(0.2, 0.9 * std::pow(err, -1.0 / 3.0));
            continue;
        }
        t += h;
        ++accepted;
        for (int a = 0; a < 3; ++a) y[a] = yn[a], F0[a] = F2[a];
        D = D2;
        r.path.insert(r.path.end(), y, y + 3);
        r.t.push_back(t);
        if (detail::max_abs3(F0) < stop) {
            r.status = DescentStatus::rest;
            return r;
        }
        h *= err == 0.0 ? 5.0 : std::min(5.0, 0.9 * std::pow(err, -1.0 / 3.0));
    }
}

}  // namespace mechsyn
