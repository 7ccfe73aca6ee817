// An explicit Runge-Kutta integrator of order 8 (DOP853: Hairer, Norsett, Wanner, Solving ODEs I, II.10) with
// its 7th-order dense output, step-size control and terminal events located by Brent's method, as scipy's
// solve_ivp(method="DOP853") does them (the same algorithm, step by step, so its results agree with scipy's to
// the integrator's tolerance). In the core because scipy's per-step Python overhead cost more than the whole
// right-hand side (simulate, control); the right-hand sides are dynamics.hpp's.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include "dop853_coefficients.hpp"

namespace mechsyn {

enum class OdeStatus { completed = 0, event = 1, too_small_step = -1, budget = -2, undefined = -3, singular = -4 };

struct OdeOptions {
    double rtol, atol, max_step;
    long max_evaluations;
};

struct OdeResult {
    std::vector<double> t, y;  // the samples at t_eval up to the end (y row-major, n per sample)
    OdeStatus status = OdeStatus::completed;
    double t_stop = 0.0;  // where an event, the budget, an undefined state or a singular law stopped it
    int event = -1;       // which terminal event
    long evaluations = 0;
};

struct OdeStop {  // thrown by a right-hand side to stop the integration (status, time)
    OdeStatus status;
    double t;
};

namespace detail {

inline double rms_norm(const double* v, int n) {
    double s = 0.0;
    for (int i = 0; i < n; ++i) s += v[i] * v[i];
    return std::sqrt(s) / std::sqrt(static_cast<double>(n));
}

// scipy.optimize.brentq (its C algorithm), on [xa, xb] with f(xa), f(xb) of opposite signs or zero
template <class F>
double brentq(F f, double xa, double xb, double xtol, double rtol, int maxiter = 100) {
    double xpre = xa, xcur = xb, xblk = 0.0, fblk = 0.0, spre = 0.0, scur = 0.0;
    double fpre = f(xpre), fcur = f(xcur);
    if (fpre == 0) return xpre;
    if (fcur == 0) return xcur;
    for (int i = 0; i < maxiter; ++i) {
        if (fpre != 0 && fcur != 0 && (std::signbit(fpre) != std::signbit(fcur))) {
            xblk = xpre, fblk = fpre;
            spre = scur = xcur - xpre;
        }
        if (std::fabs(fblk) < std::fabs(fcur)) {
            xpre = xcur, xcur = xblk, xblk = xpre;
            fpre = fcur, fcur = fblk, fblk = fpre;
        }
        const double delta = (xtol + rtol * std::fabs(xcur)) / 2;
        const double sbis = (xblk - xcur) / 2;
        if (fcur == 0 || std::fabs(sbis) < delta) return xcur;
        if (std::fabs(spre) > delta && std::fabs(fcur) < std::fabs(fpre)) {
            double stry;
            if (xpre == xblk) {
                stry = -fcur * (xcur - xpre) / (fcur - fpre);  // interpolate
            } else {  // extrapolate
                const double dpre = (fpre - fcur) / (xpre - xcur), dblk = (fblk - fcur) / (xblk - xcur);
                stry = -fcur * (fblk * dblk - fpre * dpre) / (dblk * dpre * (fblk - fpre));
            }
            if (2 * std::fabs(stry) < std::min(std::fabs(spre), 3 * std::fabs(sbis) - delta)) {
                spre = scur, scur = stry;  // good short step
            } else {
                spre = sbis, scur = sbis;  // bisect
            }
        } else {
            spre = sbis, scur = sbis;
        }
        xpre = xcur, fpre = fcur;
        xcur += std::fabs(scur) > delta ? scur : (sbis > 0 ? delta : -delta);
        fcur = f(xcur);
    }
    return xcur;
}

}  // namespace detail

// Integrate y' = f(t, y) (f(t, y, dydt), n components) from t0 to t_end, sampling at t_eval (increasing,
// within [t0, t_end]); terminal events g_k(y) (events(y, g) writes n_events values) stop it at their first
// zero. f may throw OdeStop.
template <class Rhs, class Events>
OdeResult dop853(Rhs f, Events events, int n_events, int n, double t0, double t_end, const double* y0,
                 const std::vector<double>& t_eval, const OdeOptions& opt) {
    using namespace dop853_tables;
    constexpr double SAFETY = 0.9, MIN_FACTOR = 0.2, MAX_FACTOR = 10.0, EXPONENT = -1.0 / 8.0;
    constexpr double EPS = std::numeric_limits<double>::epsilon();
    OdeResult out;
    std::vector<double> y(y0, y0 + n), y_new(n), fy(n), f_new(n), K(static_cast<std::size_t>(N_STAGES_EXTENDED) * n),
        tmp(n), scale(n), F(static_cast<std::size_t>(INTERPOLATOR_POWER) * n), g(n_events), g_new(n_events);
    auto rhs = [&](double t, const double* yy, double* dy) {
        if (++out.evaluations > opt.max_evaluations) throw OdeStop{OdeStatus::budget, t};
        double total = 0.0;
        for (int i = 0; i < n; ++i) total += yy[i];
        if (!std::isfinite(total)) throw OdeStop{OdeStatus::undefined, t};
        f(t, yy, dy);
    };
    auto stage = [&](int s, double t_base, const double* y_base, double h) {  // K[s] from the stages before it
        for (int i = 0; i < n; ++i) {
            double dy = 0.0;
            for (int j = 0; j < s; ++j) dy += K[static_cast<std::size_t>(j) * n + i] * A[s * 16 + j];
            tmp[i] = y_base[i] + dy * h;
        }
        rhs(t_base + C[s] * h, tmp.data(), &K[static_cast<std::size_t>(s) * n]);
    };
    std::size_t next = 0;  // the next t_eval sample
    double t = t0, t_old = t0, h_prev = 0.0;
    std::vector<double> y_old(n);
    auto dense = [&](double tt, double* yy) {  // the 7th-order interpolant of the last step at tt
        const double x = (tt - t_old) / h_prev;
        for (int i = 0; i < n; ++i) {
            double v = 0.0;
            for (int k = INTERPOLATOR_POWER - 1, r = 0; k >= 0; --k, ++r) {
                v += F[static_cast<std::size_t>(k) * n + i];
                v *= (r % 2 == 0) ? x : 1 - x;
            }
            yy[i] = v + y_old[i];
        }
    };
    auto build_dense = [&]() {  // the three extra stages and the interpolant's coefficients
        const double h = h_prev;
        for (int s = N_STAGES + 1; s < N_STAGES_EXTENDED; ++s) stage(s, t_old, y_old.data(), h);
        for (int i = 0; i < n; ++i) {
            const double delta = y[i] - y_old[i], f_old = K[i];
            F[i] = delta;
            F[n + i] = h * f_old - delta;
            F[2 * n + i] = 2 * delta - h * (fy[i] + f_old);
            for (int r = 0; r < INTERPOLATOR_POWER - 3; ++r) {
                double d = 0.0;
                for (int j = 0; j < N_STAGES_EXTENDED; ++j) d += D[r * 16 + j] * K[static_cast<std::size_t>(j) * n + i];
                F[static_cast<std::size_t>(3 + r) * n + i] = h * d;
            }
        }
    };
    auto sample_until = [&](double t_to) {
        for (; next < t_eval.size() && t_eval[next] <= t_to; ++next) {
            out.t.push_back(t_eval[next]);
            const std::size_t o = out.y.size();
            out.y.resize(o + n);
            dense(t_eval[next], &out.y[o]);
        }
    };
    try {
        rhs(t, y.data(), fy.data());
        if (n_events) events(y.data(), g.data());
        // the first step (Hairer, Norsett, Wanner II.4, as scipy's select_initial_step)
        double h_abs;
        {
            const double length = std::fabs(t_end - t0);
            for (int i = 0; i < n; ++i) scale[i] = opt.atol + std::fabs(y[i]) * opt.rtol;
            for (int i = 0; i < n; ++i) tmp[i] = y[i] / scale[i];
            const double d0 = detail::rms_norm(tmp.data(), n);
            for (int i = 0; i < n; ++i) tmp[i] = fy[i] / scale[i];
            const double d1 = detail::rms_norm(tmp.data(), n);
            double h0 = (d0 < 1e-5 || d1 < 1e-5) ? 1e-6 : 0.01 * d0 / d1;
            h0 = std::min(h0, length);
            std::vector<double> y1(n), f1(n);
            for (int i = 0; i < n; ++i) y1[i] = y[i] + h0 * fy[i];
            rhs(t0 + h0, y1.data(), f1.data());
            for (int i = 0; i < n; ++i) tmp[i] = (f1[i] - fy[i]) / scale[i];
            const double d2 = detail::rms_norm(tmp.data(), n) / h0;
            const double h1 = (d1 <= 1e-15 && d2 <= 1e-15) ? std::max(1e-6, h0 * 1e-3)
                                                            : std::pow(0.01 / std::max(d1, d2), 1.0 / 8.0);
            h_abs = std::min({100 * h0, h1, length, opt.max_step});
        }
        if (!t_eval.empty() && t_eval[0] == t0) {  // the start sample
            out.t.push_back(t0);
            out.y.insert(out.y.end(), y.begin(), y.end());
            next = 1;
        }
        while (t < t_end) {
            // one step (scipy's RungeKutta._step_impl)
            const double min_step = 10 * std::fabs(std::nextafter(t, std::numeric_limits<double>::infinity()) - t);
            if (h_abs > opt.max_step) h_abs = opt.max_step;
            else if (h_abs < min_step) h_abs = min_step;
            bool accepted = false, rejected = false;
            double h = 0.0, t_new = t;
            while (!accepted) {
                if (h_abs < min_step) {
                    out.status = OdeStatus::too_small_step;
                    out.t_stop = t;
                    return out;
                }
                h = h_abs;
                t_new = t + h;
                if (t_new - t_end > 0) t_new = t_end;
                h = t_new - t;
                h_abs = std::fabs(h);
                // the stages
                std::copy(fy.begin(), fy.end(), K.begin());
                for (int s = 1; s < N_STAGES; ++s) stage(s, t, y.data(), h);
                for (int i = 0; i < n; ++i) {
                    double dy = 0.0;
                    for (int j = 0; j < N_STAGES; ++j) dy += K[static_cast<std::size_t>(j) * n + i] * B[j];
                    y_new[i] = y[i] + h * dy;
                }
                rhs(t + h, y_new.data(), f_new.data());
                std::copy(f_new.begin(), f_new.end(), K.begin() + static_cast<std::ptrdiff_t>(N_STAGES) * n);
                // the error estimate (the 5th- and 3rd-order embedded estimates combined)
                double e5 = 0.0, e3 = 0.0;
                for (int i = 0; i < n; ++i) {
                    const double sc = opt.atol + std::max(std::fabs(y[i]), std::fabs(y_new[i])) * opt.rtol;
                    double a5 = 0.0, a3 = 0.0;
                    for (int j = 0; j <= N_STAGES; ++j) {
                        a5 += K[static_cast<std::size_t>(j) * n + i] * E5[j];
                        a3 += K[static_cast<std::size_t>(j) * n + i] * E3[j];
                    }
                    e5 += (a5 / sc) * (a5 / sc);
                    e3 += (a3 / sc) * (a3 / sc);
                }
                double error_norm = 0.0;
                if (!(e5 == 0 && e3 == 0)) error_norm = std::fabs(h) * e5 / std::sqrt((e5 + 0.01 * e3) * n);
                if (error_norm < 1) {
                    double factor = error_norm == 0 ? MAX_FACTOR : std::min(MAX_FACTOR, SAFETY * std::pow(error_norm, EXPONENT));
                    if (rejected) factor = std::min(1.0, factor);
                    h_abs *= factor;
                    accepted = true;
                } else {
                    h_abs *= std::max(MIN_FACTOR, SAFETY * std::pow(error_norm, EXPONENT));
                    rejected = true;
                }
            }
            h_prev = h;
            std::copy(y.begin(), y.end(), y_old.begin());
            t_old = t;
            t = t_new;
            std::copy(y_new.begin(), y_new.end(), y.begin());
            std::copy(f_new.begin(), f_new.end(), fy.begin());
            bool built = false;
            // terminal events: the first zero within the step, by Brent's method on the dense output
            if (n_events) {
                events(y.data(), g_new.data());
                double t_hit = std::numeric_limits<double>::infinity();
                int which = -1;
                for (int k = 0; k < n_events; ++k) {
                    const bool up = g[k] <= 0 && g_new[k] >= 0, down = g[k] >= 0 && g_new[k] <= 0;
                    if (!(up || down)) continue;
                    if (!built) build_dense(), built = true;
                    std::vector<double> yy(n), gg(n_events);
                    const double root = detail::brentq([&](double tt) {
                        dense(tt, yy.data());
                        events(yy.data(), gg.data());
                        return gg[k];
                    }, t_old, t, 4 * EPS, 4 * EPS);
                    if (root < t_hit) t_hit = root, which = k;
                }
                std::swap(g, g_new);
                if (which >= 0) {
                    sample_until(t_hit);
                    out.status = OdeStatus::event;
                    out.t_stop = t_hit;
                    out.event = which;
                    return out;
                }
            }
            if (next < t_eval.size() && t_eval[next] <= t) {
                if (!built) build_dense(), built = true;
                sample_until(t);
            }
        }
    } catch (const OdeStop& stop) {
        out.status = stop.status;
        out.t_stop = stop.t;
    }
    return out;
}

}  // namespace mechsyn
