// mechsyn._core: the compiled physics of mechsyn (nanobind bindings). Python wrappers with the public
// signatures live in mechsyn.statics; arrays arrive C-contiguous float64 (the wrappers make them so).
#include <nanobind/nanobind.h>
#include <nanobind/ndarray.h>
#include <nanobind/stl/string.h>
#include <nanobind/stl/vector.h>
#include <nanobind/stl/tuple.h>

#include <algorithm>
#include <atomic>
#include <cstdint>
#include <initializer_list>
#include <thread>
#include <stdexcept>
#include <string>
#include <tuple>
#include <vector>

#include "certify.hpp"
#include "descent.hpp"
#include "dynamics.hpp"
#include "ode.hpp"
#include "potential.hpp"
#include "statics.hpp"

namespace nb = nanobind;
using namespace nb::literals;
using mechsyn::Derivatives;
using mechsyn::Elements;
using mechsyn::Springs;

using In = nb::ndarray<const double, nb::c_contig, nb::device::cpu>;
using InInt = nb::ndarray<const std::int64_t, nb::c_contig, nb::device::cpu>;
template <class T>
using Out = nb::ndarray<nb::numpy, T>;

namespace {

// A new numpy array of the given shape owning its buffer.
template <class T>
Out<T> new_array(std::initializer_list<std::size_t> shape, T** data) {
    std::size_t size = 1;
    for (std::size_t s : shape) size *= s;
    T* buf = new T[size > 0 ? size : 1]();
    nb::capsule owner(buf, [](void* p) noexcept { delete[] static_cast<T*>(p); });
    *data = buf;
    return Out<T>(buf, shape.size(), shape.begin(), owner);
}

// fn(j) for j in [0, n), split over the machine's cores (at most 8 threads; one for small n). Every j is
// independent and written to its own output, so the results do not depend on the split.
std::atomic<unsigned> thread_limit{8};  // set_threads: a process that runs beside others (a sweep worker) takes 1

template <class F>
void parallel_for(std::size_t n, F fn, std::size_t min_per_thread = 64) {
    const std::size_t hw = std::max(1u, std::thread::hardware_concurrency());
    const std::size_t threads = std::min<std::size_t>({hw, static_cast<std::size_t>(std::max(1u, thread_limit.load())),
                                                       std::max<std::size_t>(1, n / min_per_thread)});
    if (threads <= 1) {
        for (std::size_t j = 0; j < n; ++j) fn(j);
        return;
    }
    std::vector<std::thread> pool;
    const std::size_t chunk = (n + threads - 1) / threads;
    for (std::size_t t = 0; t < threads; ++t)
        pool.emplace_back([&, t] {
            for (std::size_t j = t * chunk; j < std::min(n, (t + 1) * chunk); ++j) fn(j);
        });
    for (auto& th : pool) th.join();
}

void expect(bool ok, const std::string& what) {
    if (!ok) throw std::invalid_argument(what);
}

Springs springs_of(const In& model) {
    expect(model.ndim() == 2 && model.shape(0) == mechsyn::PACKED_ROWS && model.shape(1) == 3,
           "model: a (10, 3) array (ax, ay, px, py, k, L, then the loads)");
    return Springs::from_rows(model.data());
}

std::size_t poses_of(const In& q, const char* name) {
    expect(q.ndim() == 2 && q.shape(1) == 3, std::string(name) + ": an (n, 3) array of poses");
    return q.shape(0);
}

// (V (M, N), grad V (M, N, 3), hess V (M, N, 3, 3)) of M models (M, 10, 3) at their poses (M, N, 3).
auto derivatives(const In& models, const In& q, int torque_leg, double tau) {
    expect(models.ndim() == 3 && models.shape(1) == mechsyn::PACKED_ROWS && models.shape(2) == 3, "models: an (m, 10, 3) array");
    expect(q.ndim() == 3 && q.shape(0) == models.shape(0) && q.shape(2) == 3, "q: an (m, n, 3) array");
    expect(torque_leg >= -1 && torque_leg < 3, "torque_leg: 0, 1, 2 or -1");
    const std::size_t M = q.shape(0), N = q.shape(1);
    double *V, *g, *H;
    auto aV = new_array<double>({M, N}, &V);
    auto ag = new_array<double>({M, N, 3}, &g);
    auto aH = new_array<double>({M, N, 3, 3}, &H);
    const int full[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    {
        nb::gil_scoped_release release;
        for (std::size_t a = 0; a < M; ++a) {
            const Springs m = Springs::from_rows(models.data() + mechsyn::PACKED_SIZE * a);
            Elements el{&m};
            el.torque_leg = torque_leg;
            el.tau = tau;
            for (std::size_t j = 0; j < N; ++j) {
                const double* x = q.data() + 3 * (a * N + j);
                const Derivatives<double> D = mechsyn::derivatives(el, x[0], x[1], x[2]);
                const std::size_t o = a * N + j;
                V[o] = D.V;
                for (int c = 0; c < 3; ++c) g[3 * o + c] = D.g[c];
                for (int c = 0; c < 9; ++c) H[9 * o + c] = D.h[full[c]];
            }
        }
    }
    return std::make_tuple(aV, ag, aH);
}

// Per-spring length derivatives of M models (M, 10, 3) at poses (M, N, 3): (dl (M, N, 3 springs, 3),
// d2l (M, N, 3 springs, 3, 3)).
auto length_derivatives(const In& models, const In& q) {
    expect(models.ndim() == 3 && models.shape(1) == mechsyn::PACKED_ROWS && models.shape(2) == 3, "models: an (m, 10, 3) array");
    expect(q.ndim() == 3 && q.shape(0) == models.shape(0) && q.shape(2) == 3, "q: an (m, n, 3) array");
    const std::size_t M = q.shape(0), N = q.shape(1);
    double *dl, *d2l;
    auto a1 = new_array<double>({M, N, 3, 3}, &dl);
    auto a2 = new_array<double>({M, N, 3, 3, 3}, &d2l);
    const int full[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    nb::gil_scoped_release release;
    for (std::size_t a = 0; a < M; ++a) {
        const Springs m = Springs::from_rows(models.data() + mechsyn::PACKED_SIZE * a);
        for (std::size_t j = 0; j < N; ++j) {
            const double* x = q.data() + 3 * (a * N + j);
            const double c = std::cos(x[2]), s = std::sin(x[2]);
            const std::size_t o = a * N + j;
            for (int i = 0; i < 3; ++i) {
                const auto G = mechsyn::spring_geometry(m.s[i], x[0], x[1], c, s);
                double g[3], h[6];
                mechsyn::length_terms(G, g, h);
                for (int k = 0; k < 3; ++k) dl[9 * o + 3 * i + k] = g[k];
                for (int k = 0; k < 9; ++k) d2l[27 * o + 9 * i + k] = h[full[k]];
            }
        }
    }
    return std::make_tuple(a1, a2);
}

// The rows (gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp) (9, n) at poses q (n, 3); exclude (n,) or empty: per pose,
// a spring left out (-1 for none).
Out<double> rows(const In& model, const In& q, const InInt& exclude) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q, "q");
    expect(exclude.size() == 0 || (exclude.ndim() == 1 && exclude.shape(0) == n), "exclude: (n,) or empty");
    double* K;
    auto out = new_array<double>({9, n}, &K);
    nb::gil_scoped_release release;
    for (std::size_t j = 0; j < n; ++j) {
        Elements el{&m};
        if (exclude.size()) {
            el.exclude = static_cast<int>(exclude.data()[j]);
            expect(el.exclude >= -1 && el.exclude < 3, "exclude: 0, 1, 2 or -1");
        }
        const double* x = q.data() + 3 * j;
        const Derivatives<double> D = mechsyn::derivatives(el, x[0], x[1], x[2]);
        for (int c = 0; c < 3; ++c) K[c * n + j] = D.g[c];
        for (int c = 0; c < 6; ++c) K[(3 + c) * n + j] = D.h[c];
    }
    return out;
}

// Leg `leg`'s absolute angle theta (n,), its gradient (n, 3) and Hessian (n, 3, 3) at poses q (n, 3).
auto leg_angle(const In& model, const In& q, int leg) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q, "q");
    expect(leg >= 0 && leg < 3, "leg: 0, 1 or 2");
    double *th, *g, *H;
    auto ath = new_array<double>({n}, &th);
    auto ag = new_array<double>({n, 3}, &g);
    auto aH = new_array<double>({n, 3, 3}, &H);
    const int full[9] = {0, 1, 2, 1, 3, 4, 2, 4, 5};
    for (std::size_t j = 0; j < n; ++j) {
        const double* x = q.data() + 3 * j;
        const auto G = mechsyn::spring_geometry(m.s[leg], x[0], x[1], std::cos(x[2]), std::sin(x[2]));
        double gg[3], hh[6];
        mechsyn::leg_angle_terms(G, th[j], gg, hh);
        for (int c = 0; c < 3; ++c) g[3 * j + c] = gg[c];
        for (int c = 0; c < 9; ++c) H[9 * j + c] = hh[full[c]];
    }
    return std::make_tuple(ath, ag, aH);
}

auto newton(const In& model, const In& q0, double R, double a0x, double a0y, int maxit, double tol) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q0, "q0");
    double* q;
    std::uint8_t* done;
    auto aq = new_array<double>({n, 3}, &q);
    auto ad = new_array<std::uint8_t>({n}, &done);
    {
        nb::gil_scoped_release release;
        const double* x0 = q0.data();
        parallel_for(n, [&](std::size_t j) {
            mechsyn::newton_multistart(m, x0 + 3 * j, 1, R, a0x, a0y, maxit, tol, q + 3 * j, done + j);
        }, 128);
    }
    return std::make_tuple(aq, ad);
}

// Full Newton from each pose q (n, 3) (see newton_point): (q (n, 3), converged (n,)).
auto newton_points(const In& model, const In& q0, int leg, double tau, int maxit, const In& step_abs, double step_rel,
                   double g_tol) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q0, "q");
    expect(leg >= -1 && leg < 3 && step_abs.size() == 3, "leg: -1, 0, 1 or 2; step_abs: (3,)");
    double* q;
    std::uint8_t* ok;
    auto aq = new_array<double>({n, 3}, &q);
    auto ao = new_array<std::uint8_t>({n}, &ok);
    std::copy(q0.data(), q0.data() + 3 * n, q);
    nb::gil_scoped_release release;
    for (std::size_t j = 0; j < n; ++j)
        ok[j] = mechsyn::newton_point(m, leg, tau, q + 3 * j, maxit, step_abs.data(), step_rel, g_tol);
    return std::make_tuple(aq, ao);
}

Out<double> damped_newton(const In& model, const In& q0, int leg, double tau, int iterations, double max_t) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q0, "q");
    expect(leg >= 0 && leg < 3 && iterations >= 0 && max_t > 0, "leg: 0, 1 or 2; iterations >= 0; max_t > 0");
    double* q;
    auto aq = new_array<double>({n, 3}, &q);
    std::copy(q0.data(), q0.data() + 3 * n, q);
    nb::gil_scoped_release release;
    mechsyn::damped_newton(m, leg, tau, q, n, iterations, max_t);
    return aq;
}

// A branch's corrector from y_pred (4,) along the tangent t (4,): (y (4,), iterations or -1). kind: "torque"
// (at base joint legs[0]), "stiffness" or "free_length" (of the springs legs).
auto branch_correct(const In& model, const std::string& kind, const std::vector<int>& legs, const In& y_pred,
                    const In& t, const In& S, const In& fscale) {
    const Springs m = springs_of(model);
    mechsyn::BranchParameter par{kind == "torque" ? 0 : kind == "stiffness" ? 1 : kind == "free_length" ? 2 : -1, 0,
                                 {false, false, false}};
    expect(par.kind >= 0, "kind: torque, stiffness or free_length");
    expect(!legs.empty() && legs.size() <= 3, "legs: one to three springs");
    for (int i : legs) {
        expect(i >= 0 && i < 3, "legs: 0, 1 or 2");
        par.legs[i] = true;
    }
    par.leg = legs[0];
    expect(y_pred.size() == 4 && t.size() == 4 && S.size() == 4 && fscale.size() == 3, "y_pred, t, S: (4,); fscale: (3,)");
    double* y;
    auto ay = new_array<double>({4}, &y);
    std::copy(y_pred.data(), y_pred.data() + 4, y);
    const int its = mechsyn::branch_correct(m, par, y, y_pred.data(), t.data(), S.data(), fscale.data());
    return std::make_tuple(ay, its);
}

auto polish(const In& model, const In& q0, int steps) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q0, "q");
    double *q, *res;
    auto aq = new_array<double>({n, 3}, &q);
    auto ar = new_array<double>({n}, &res);
    std::copy(q0.data(), q0.data() + 3 * n, q);
    {
        nb::gil_scoped_release release;
        mechsyn::polish(m, q, n, steps, res);
    }
    return std::make_tuple(aq, ar);
}

Out<double> extended_polish(const In& model, const In& q0, int steps) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(q0, "q");
    double* q;
    auto aq = new_array<double>({n, 3}, &q);
    std::copy(q0.data(), q0.data() + 3 * n, q);
    nb::gil_scoped_release release;
    mechsyn::extended_polish(m, q, n, steps);
    return aq;
}

auto collapse_newton(const In& model, const InInt& legs, const In& v0, int maxit, double tol) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(v0, "v0");
    expect(legs.ndim() == 1 && legs.shape(0) == n, "legs: (n,)");
    for (std::size_t j = 0; j < n; ++j) expect(legs.data()[j] >= 0 && legs.data()[j] < 3, "legs: 0, 1 or 2");
    double* v;
    std::uint8_t* done;
    auto av = new_array<double>({n, 3}, &v);
    auto ad = new_array<std::uint8_t>({n}, &done);
    {
        nb::gil_scoped_release release;
        parallel_for(n, [&](std::size_t j) {
            mechsyn::collapse_newton(m, legs.data() + j, v0.data() + 3 * j, 1, maxit, tol, v + 3 * j, done + j);
        }, 128);
    }
    return std::make_tuple(av, ad);
}

// The reduced system of the collapse coordinates at v (n, 3) about the springs legs (n,): (F (n, 3), J (n, 3, 3)).
auto collapse_system(const In& model, const InInt& legs, const In& v) {
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(v, "v");
    expect(legs.ndim() == 1 && legs.shape(0) == n, "legs: (n,)");
    double *F, *J;
    auto aF = new_array<double>({n, 3}, &F);
    auto aJ = new_array<double>({n, 3, 3}, &J);
    for (std::size_t j = 0; j < n; ++j) {
        expect(legs.data()[j] >= 0 && legs.data()[j] < 3, "legs: 0, 1 or 2");
        mechsyn::collapse_system(m, static_cast<int>(legs.data()[j]), v.data() + 3 * j, F + 3 * j, J + 9 * j);
    }
    return std::make_tuple(aF, aJ);
}

using InBool = nb::ndarray<const std::uint8_t, nb::c_contig, nb::device::cpu>;

std::vector<mechsyn::Box> boxes_of(const In& lo, const In& hi, const char* name) {
    const std::size_t n = poses_of(lo, name);
    expect(hi.ndim() == 2 && hi.shape(0) == n && hi.shape(1) == 3, std::string(name) + ": lo and hi of one shape");
    std::vector<mechsyn::Box> out(n);
    for (std::size_t j = 0; j < n; ++j)
        for (int a = 0; a < 3; ++a) out[j].lo[a] = lo.data()[3 * j + a], out[j].hi[a] = hi.data()[3 * j + a];
    return out;
}

// The certificate's tests on boxes (lo, hi) (n, 3), polar (n,) flags: (decided (n,), one root proven (n,),
// Cartesian hulls lo (n, 3), hi (n, 3)).
auto examine(const In& model, double a0x, double a0y, double R, const In& lo, const In& hi, const InBool& polar,
             const In& root_lo, const In& root_hi) {
    mechsyn::require_round_to_nearest();
    const Springs m = springs_of(model);
    const auto boxes = boxes_of(lo, hi, "boxes");
    const std::size_t n = boxes.size();
    expect(polar.ndim() == 1 && polar.shape(0) == n, "polar: (n,)");
    const auto roots = root_lo.shape(0) ? boxes_of(root_lo, root_hi, "root boxes") : std::vector<mechsyn::Box>();
    std::uint8_t *decided, *one;
    double *clo, *chi;
    auto ad = new_array<std::uint8_t>({n}, &decided);
    auto ao = new_array<std::uint8_t>({n}, &one);
    auto al = new_array<double>({n, 3}, &clo);
    auto ah = new_array<double>({n, 3}, &chi);
    {
        nb::gil_scoped_release release;
        parallel_for(n, [&](std::size_t j) {
            const auto e = mechsyn::examine(m, a0x, a0y, R, boxes[j], polar.data()[j] != 0, roots.data(), roots.size());
            decided[j] = e.decided, one[j] = e.one;
            for (int a = 0; a < 3; ++a) clo[3 * j + a] = e.hull.lo[a], chi[3 * j + a] = e.hull.hi[a];
        }, 256);
    }
    return std::make_tuple(ad, ao, al, ah);
}

// For each root (n, 3), the first of the boxes root +- half[level] (levels, 3) in which Krawczyk proves it the
// only equilibrium (the largest, with half ordered largest first): (lo (n, 3), hi (n, 3), proven (n,)).
auto root_boxes(const In& model, const In& roots, const In& half) {
    mechsyn::require_round_to_nearest();
    const Springs m = springs_of(model);
    const std::size_t n = poses_of(roots, "roots"), levels = poses_of(half, "half");
    double *lo, *hi;
    std::uint8_t* ok;
    auto al = new_array<double>({n, 3}, &lo);
    auto ah = new_array<double>({n, 3}, &hi);
    auto ao = new_array<std::uint8_t>({n}, &ok);
    nb::gil_scoped_release release;
    for (std::size_t j = 0; j < n; ++j) {
        for (std::size_t k = 0; k < levels && !ok[j]; ++k) {
            mechsyn::Box b;
            for (int a = 0; a < 3; ++a) {
                b.lo[a] = roots.data()[3 * j + a] - half.data()[3 * k + a];
                b.hi[a] = roots.data()[3 * j + a] + half.data()[3 * k + a];
            }
            const auto T = mechsyn::box_terms(m, mechsyn::I(b.lo[0], b.hi[0]), mechsyn::I(b.lo[1], b.hi[1]),
                                              mechsyn::I(b.lo[2], b.hi[2]));
            bool fine = true;
            for (int i = 0; i < 3; ++i) fine = fine && T.s[i].l.lo > 0.0;
            if (!fine) continue;
            const auto Tc = mechsyn::box_terms(m, mechsyn::I(0.5 * (b.lo[0] + b.hi[0])), mechsyn::I(0.5 * (b.lo[1] + b.hi[1])),
                                               mechsyn::I(0.5 * (b.lo[2] + b.hi[2])));
            bool ex, one;
            mechsyn::regular(m, b, T, Tc, ex, one);
            if (one) {
                ok[j] = 1;
                for (int a = 0; a < 3; ++a) lo[3 * j + a] = b.lo[a], hi[3 * j + a] = b.hi[a];
            }
        }
    }
    return std::make_tuple(al, ah, ao);
}

// Interval (grad V (n, 3), hess V upper triangle (n, 6)) over boxes, as (lo, hi) pairs: for the tests.
auto box_derivatives(const In& model, const In& lo, const In& hi) {
    mechsyn::require_round_to_nearest();
    const Springs m = springs_of(model);
    const auto boxes = boxes_of(lo, hi, "boxes");
    const std::size_t n = boxes.size();
    double *glo, *ghi, *hlo, *hhi;
    auto a1 = new_array<double>({n, 3}, &glo);
    auto a2 = new_array<double>({n, 3}, &ghi);
    auto a3 = new_array<double>({n, 6}, &hlo);
    auto a4 = new_array<double>({n, 6}, &hhi);
    const bool all[3] = {true, true, true};
    for (std::size_t j = 0; j < n; ++j) {
        const mechsyn::Box& b = boxes[j];
        const auto T = mechsyn::box_terms(m, mechsyn::I(b.lo[0], b.hi[0]), mechsyn::I(b.lo[1], b.hi[1]),
                                          mechsyn::I(b.lo[2], b.hi[2]));
        mechsyn::I g[3], h[6];
        mechsyn::box_derivatives(m, T, all, g, h);
        for (int a = 0; a < 3; ++a) glo[3 * j + a] = g[a].lo, ghi[3 * j + a] = g[a].hi;
        for (int p = 0; p < 6; ++p) hlo[6 * j + p] = h[p].lo, hhi[6 * j + p] = h[p].hi;
    }
    return std::make_tuple(a1, a2, a3, a4);
}

// One interval operation elementwise on (a_lo, a_hi) and (b_lo, b_hi) (n,): for the tests of the rounding.
auto interval_op(const std::string& op, const In& alo, const In& ahi, const In& blo, const In& bhi) {
    mechsyn::require_round_to_nearest();
    const std::size_t n = alo.size();
    expect(ahi.size() == n && blo.size() == n && bhi.size() == n, "interval_op: arrays of one size");
    double *lo, *hi;
    auto al = new_array<double>({n}, &lo);
    auto ah = new_array<double>({n}, &hi);
    using mechsyn::I;
    for (std::size_t j = 0; j < n; ++j) {
        const I a(alo.data()[j], ahi.data()[j]), b(blo.data()[j], bhi.data()[j]);
        I r;
        if (op == "add") r = a + b;
        else if (op == "sub") r = a - b;
        else if (op == "mul") r = a * b;
        else if (op == "div") r = a / b;
        else if (op == "sqr") r = mechsyn::sqr(a);
        else if (op == "sqrt") r = mechsyn::sqrt(a);
        else if (op == "cos") r = mechsyn::cos(a);
        else if (op == "sin") r = mechsyn::sin(a);
        else throw std::invalid_argument("interval_op: add, sub, mul, div, sqr, sqrt, cos or sin");
        lo[j] = r.lo, hi[j] = r.hi;
    }
    return std::make_tuple(al, ah);
}

// The Cartesian boxes (x, y, phi) holding boxes (lo, hi) (n, 3) of the cover: polar ones (polar (n,)) through
// their outward-rounded hull, Cartesian ones as they are.
auto hulls(double a0x, double a0y, const In& lo, const In& hi, const InBool& polar) {
    mechsyn::require_round_to_nearest();
    const auto boxes = boxes_of(lo, hi, "boxes");
    const std::size_t n = boxes.size();
    expect(polar.ndim() == 1 && polar.shape(0) == n, "polar: (n,)");
    double *clo, *chi;
    auto al = new_array<double>({n, 3}, &clo);
    auto ah = new_array<double>({n, 3}, &chi);
    for (std::size_t j = 0; j < n; ++j) {
        const mechsyn::Box b = polar.data()[j] ? mechsyn::polar_hull(a0x, a0y, boxes[j]) : boxes[j];
        for (int a = 0; a < 3; ++a) clo[3 * j + a] = b.lo[a], chi[3 * j + a] = b.hi[a];
    }
    return std::make_tuple(al, ah);
}

// The polar gradient (n, 3) and its Jacobian (n, 3, 3) over polar boxes (lo, hi), as (lo, hi) pairs, and the
// exclusion test's verdict (n,): for the tests.
auto polar_terms(const In& model, double a0x, double a0y, const In& lo, const In& hi) {
    mechsyn::require_round_to_nearest();
    const Springs m = springs_of(model);
    const auto boxes = boxes_of(lo, hi, "boxes");
    const std::size_t n = boxes.size();
    double *glo, *ghi, *jlo, *jhi;
    std::uint8_t* excl;
    auto a1 = new_array<double>({n, 3}, &glo);
    auto a2 = new_array<double>({n, 3}, &ghi);
    auto a3 = new_array<double>({n, 3, 3}, &jlo);
    auto a4 = new_array<double>({n, 3, 3}, &jhi);
    auto a5 = new_array<std::uint8_t>({n}, &excl);
    using mechsyn::I;
    for (std::size_t j = 0; j < n; ++j) {
        const mechsyn::Box& b = boxes[j];
        const I P(b.lo[0], b.hi[0]), Th(b.lo[1], b.hi[1]), Ph(b.lo[2], b.hi[2]);
        const auto T = mechsyn::polar_terms(m, a0x, a0y, P, Th, Ph);
        I G[3], J[3][3];
        mechsyn::polar_gradient(m, T, G);
        mechsyn::polar_jacobian(m, T, P, J);
        for (int a = 0; a < 3; ++a) {
            glo[3 * j + a] = G[a].lo, ghi[3 * j + a] = G[a].hi;
            for (int c = 0; c < 3; ++c) jlo[9 * j + 3 * a + c] = J[a][c].lo, jhi[9 * j + 3 * a + c] = J[a][c].hi;
        }
        excl[j] = mechsyn::polar_excluded(m, a0x, a0y, b);
    }
    return std::make_tuple(a1, a2, a3, a4, a5);
}

// The roots of the collapsed joints' moment on all three curves (statics.hpp singular_roots): (legs (k,),
// phi (k,), slope (k,), h (k,), F (k, 2)).
auto singular_roots(const In& model, int samples) {
    const Springs m = springs_of(model);
    expect(samples >= 8, "samples >= 8");
    std::vector<mechsyn::SingularRoot> r;
    {
        nb::gil_scoped_release release;
        r = mechsyn::singular_roots(m, samples);
    }
    const std::size_t k = r.size();
    std::int64_t *leg, *slope;
    double *phi, *h, *F;
    auto a1 = new_array<std::int64_t>({k}, &leg);
    auto a2 = new_array<double>({k}, &phi);
    auto a3 = new_array<std::int64_t>({k}, &slope);
    auto a4 = new_array<double>({k}, &h);
    auto a5 = new_array<double>({k, 2}, &F);
    for (std::size_t j = 0; j < k; ++j)
        leg[j] = r[j].leg, phi[j] = r[j].phi, slope[j] = r[j].slope, h[j] = r[j].h, F[2 * j] = r[j].F[0], F[2 * j + 1] = r[j].F[1];
    return std::make_tuple(a1, a2, a3, a4, a5);
}

// The other springs' moment h (n,) about B_leg = A_leg, their force F = -grad_t (n, 2) and dh/dphi (n,) on the
// collapse curves of the springs legs (n,) at the angles phi (n,).
auto collapse_moment(const In& model, const InInt& legs, const In& phi) {
    const Springs m = springs_of(model);
    const std::size_t n = phi.size();
    expect(legs.ndim() == 1 && legs.shape(0) == n && phi.ndim() == 1, "legs, phi: (n,) each");
    double *h, *F, *dh;
    auto ah = new_array<double>({n}, &h);
    auto aF = new_array<double>({n, 2}, &F);
    auto ad = new_array<double>({n}, &dh);
    for (std::size_t j = 0; j < n; ++j) expect(legs.data()[j] >= 0 && legs.data()[j] < 3, "legs: 0, 1 or 2");
    {
        nb::gil_scoped_release release;
        for (std::size_t j = 0; j < n; ++j) {
            const double v[3] = {0.0, 0.0, phi.data()[j]};
            double Fs[3], J[9], g[3];
            mechsyn::collapse_system(m, static_cast<int>(legs.data()[j]), v, Fs, J, g);
            h[j] = Fs[2], dh[j] = J[8], F[2 * j] = -g[0], F[2 * j + 1] = -g[1];
        }
    }
    return std::make_tuple(ah, aF, ad);
}

mechsyn::Body body_of(const In& body) {
    expect(body.ndim() == 1 && body.shape(0) == 7, "body: (7,) (m, I, c_x, c_y, damping 1..3)");
    const mechsyn::Body b = mechsyn::Body::from(body.data());
    expect(b.m > 0 && b.I > 0, "body: mass and inertia must be > 0");
    return b;
}

// q'' (n, 3) and the power of damping and actuators (n,) at states (q, qd) (n, 3) under torques u (n, 3).
auto motion(const In& model, const In& body, const In& q, const In& qd, const In& u) {
    const Springs m = springs_of(model);
    const mechsyn::Body b = body_of(body);
    const std::size_t n = poses_of(q, "q");
    expect(poses_of(qd, "qd") == n && poses_of(u, "u") == n, "q, qd, u: (n, 3) each");
    double *qdd, *power;
    auto aq = new_array<double>({n, 3}, &qdd);
    auto ap = new_array<double>({n}, &power);
    nb::gil_scoped_release release;
    for (std::size_t j = 0; j < n; ++j) {
        const mechsyn::Motion M = mechsyn::motion(m, b, q.data() + 3 * j, qd.data() + 3 * j, u.data() + 3 * j);
        for (int a = 0; a < 3; ++a) qdd[3 * j + a] = M.qdd[a];
        power[j] = M.power;
    }
    return std::make_tuple(aq, ap);
}

// RK4 over one segment for each of n states X (n, 6) under torque ramps ua -> ub (n,) at base joint leg.
Out<double> rk4_segments(const In& model, const In& body, const In& X, const In& ua, const In& ub, int leg, double h,
                         int sub) {
    const Springs m = springs_of(model);
    const mechsyn::Body b = body_of(body);
    expect(X.ndim() == 2 && X.shape(1) == 6, "X: an (n, 6) array of states");
    const std::size_t n = X.shape(0);
    expect(ua.size() == n && ub.size() == n, "ua, ub: (n,) each");
    expect(leg >= 0 && leg < 3 && sub >= 1, "leg: 0, 1 or 2; sub >= 1");
    double* out;
    auto ao = new_array<double>({n, 6}, &out);
    std::copy(X.data(), X.data() + 6 * n, out);
    nb::gil_scoped_release release;
    parallel_for(n, [&](std::size_t j) { mechsyn::rk4_segment(m, b, out + 6 * j, leg, ua.data()[j], ub.data()[j], h, sub); }, 8);
    return ao;
}

struct ComputedTorqueLaw {
    mechsyn::ComputedTorque law;
    std::tuple<std::vector<double>, std::vector<double>> operator()(double t, const In& q, const In& qd) const {
        expect(q.size() == 3 && qd.size() == 3, "q, qd: (3,) each");
        double u[3], qdd[3];
        law(t, q.data(), qd.data(), u, qdd);
        return {std::vector<double>(u, u + law.p), std::vector<double>(qdd, qdd + 3)};
    }
};

using OdeOut = std::tuple<Out<double>, Out<double>, int, double, int, long>;

OdeOut ode_out(const mechsyn::OdeResult& r, std::size_t n) {
    double *t, *y;
    const std::size_t k = r.t.size();
    auto at = new_array<double>({k}, &t);
    auto ay = new_array<double>({k, n}, &y);
    std::copy(r.t.begin(), r.t.end(), t);
    std::copy(r.y.begin(), r.y.end(), y);
    return {at, ay, static_cast<int>(r.status), r.t_stop, r.event, r.evaluations};
}

std::vector<double> samples_of(const In& t_eval, double t_end) {
    expect(t_eval.ndim() == 1, "t_eval: (k,)");
    std::vector<double> v(t_eval.data(), t_eval.data() + t_eval.size());
    for (std::size_t i = 0; i < v.size(); ++i)
        expect(v[i] >= 0.0 && v[i] <= t_end && (i == 0 || v[i] > v[i - 1]), "t_eval: increasing, within [0, t_end]");
    return v;
}

// The gradient flow q' = -grad V of one model (10, 3) from q0 (3,) until max |grad V| < stop (descent.hpp):
// (t (n,), path (n, 3): the accepted steps' flow times and poses, q0 at 0 first; status 1 rest, 0 flow time
// spent, -1 undefined, -2 budget; evaluations).
auto descend(const In& model, const In& q0, double rtol, double atol, double stop, double max_time, long max_steps) {
    const Springs m = springs_of(model);
    expect(q0.size() == 3, "q0: (3,)");
    expect(rtol > 0 && atol > 0 && stop > 0 && max_time > 0 && max_steps > 0, "rtol, atol, stop, max_time, max_steps > 0");
    mechsyn::DescentResult r;
    {
        nb::gil_scoped_release release;
        r = mechsyn::descend(Elements{&m}, q0.data(), rtol, atol, stop, max_time, max_steps);
    }
    double *t, *path;
    auto at = new_array<double>({r.t.size()}, &t);
    auto out = new_array<double>({r.t.size(), 3}, &path);
    std::copy(r.t.begin(), r.t.end(), t);
    std::copy(r.path.begin(), r.path.end(), path);
    return std::make_tuple(at, out, static_cast<int>(r.status), r.evaluations);
}

// Free or actuated motion from y0 = (q, q', W) (7,) over [0, t_end] (DOP853 in the core), sampled at t_eval;
// stops when a spring is shorter than `floor`. Torques: the table (times (m,), torques (m, 3)).
OdeOut simulate_motion(const In& model, const In& body, const In& y0, double t_end, const In& t_eval, double rtol,
                       double atol, double max_step, long max_evaluations, double floor, const In& times,
                       const In& torques) {
    const Springs m = springs_of(model);
    const mechsyn::Body b = body_of(body);
    expect(y0.size() == 7 && t_end > 0, "y0: (7,); t_end > 0");
    expect(times.ndim() == 1 && times.size() >= 1 && torques.size() == 3 * times.size(), "times (m,), torques (m, 3)");
    const mechsyn::TorqueProfile prof{std::vector<double>(times.data(), times.data() + times.size()),
                                      std::vector<double>(torques.data(), torques.data() + torques.size())};
    const std::vector<double> te = samples_of(t_eval, t_end);
    const mechsyn::OdeOptions opt{rtol, atol, max_step, max_evaluations};
    mechsyn::OdeResult r;
    {
        nb::gil_scoped_release release;
        auto f = [&](double t, const double* y, double* dy) {
            double u[3];
            prof.at(t, u);
            const mechsyn::Motion M = mechsyn::motion(m, b, y, y + 3, u);
            for (int a = 0; a < 3; ++a) dy[a] = y[3 + a], dy[3 + a] = M.qdd[a];
            dy[6] = M.power;
        };
        auto g = [&](const double* y, double* out) { out[0] = mechsyn::shortest_spring(m, y) - floor; };
        r = mechsyn::dop853(f, g, 1, 7, 0.0, t_end, y0.data(), te, opt);
    }
    return ode_out(r, 7);
}

ComputedTorqueLaw make_law(const In& model, const In& body, const std::string& kind, const std::vector<int>& legs,
                           const std::vector<double>& y0, const std::vector<double>& dy, const std::vector<bool>& angular,
                           double duration, double kp, double kd) {
    mechsyn::ComputedTorque L{};
    L.m = springs_of(model);
    L.b = body_of(body);
    const char* kinds[4] = {"pose", "origin", "com", "theta"};
    L.kind = -1;
    for (int k = 0; k < 4; ++k)
        if (kind == kinds[k]) L.kind = k;
    expect(L.kind >= 0, "kind: pose, origin, com or theta");
    L.p = static_cast<int>(legs.size());
    expect(L.p >= 1 && L.p <= 3 && y0.size() == legs.size() && dy.size() == legs.size() && angular.size() == legs.size(),
           "legs, y0, dy, angular: 1 to 3 entries each");
    for (int k = 0; k < L.p; ++k) {
        expect(legs[k] >= 0 && legs[k] < 3, "legs: 0, 1 or 2");
        L.legs[k] = legs[k], L.y0[k] = y0[k], L.dy[k] = dy[k], L.angular[k] = angular[k];
    }
    expect(duration > 0, "duration must be > 0");
    L.duration = duration, L.kp = kp, L.kd = kd;
    return ComputedTorqueLaw{L};
}

// The closed loop of a computed-torque law from y0 = (q, q') (6,) over [0, t_end], sampled at t_eval; stops
// when a spring is shorter than `floor` (event 0) or the platform leaves the disk of radius `reach` about a0
// (event 1), or where the decoupling matrix is singular (status -4).
OdeOut control_motion(const ComputedTorqueLaw& law, const In& y0, double t_end, const In& t_eval, double rtol,
                      double atol, long max_evaluations, double floor, double reach, double a0x, double a0y) {
    expect(y0.size() == 6 && t_end > 0, "y0: (6,); t_end > 0");
    const std::vector<double> te = samples_of(t_eval, t_end);
    const mechsyn::OdeOptions opt{rtol, atol, std::numeric_limits<double>::infinity(), max_evaluations};
    mechsyn::OdeResult r;
    {
        nb::gil_scoped_release release;
        auto f = [&](double t, const double* y, double* dy) {
            double u[3], qdd[3];
            try {
                law.law(t, y, y + 3, u, qdd);
            } catch (const mechsyn::SingularDecoupling&) {
                throw mechsyn::OdeStop{mechsyn::OdeStatus::singular, t};
            }
            for (int a = 0; a < 3; ++a) dy[a] = y[3 + a], dy[3 + a] = qdd[a];
        };
        auto g = [&](const double* y, double* out) {
            out[0] = mechsyn::shortest_spring(law.law.m, y) - floor;
            out[1] = reach - std::hypot(y[0] - a0x, y[1] - a0y);
        };
        r = mechsyn::dop853(f, g, 2, 6, 0.0, t_end, y0.data(), te, opt);
    }
    return ode_out(r, 6);
}

}  // namespace

NB_MODULE(_core, mod) {
    mod.doc() = "mechsyn's compiled physics (C++17): the spring 3-RPR potential and the equilibrium search loops";
    mod.def("set_threads", [](unsigned n) { thread_limit = std::max(1u, std::min(n, 64u)); }, "n"_a,
            "the most threads one call may use (default 8, never more than the machine's cores)");
    mod.def("derivatives", &derivatives, "models"_a, "q"_a, "torque_leg"_a = -1, "tau"_a = 0.0,
            "(V (m, n), grad V (m, n, 3), hess V (m, n, 3, 3)) of m models (m, 10, 3) at poses (m, n, 3); an optional "
            "torque tau (N m) at base joint torque_leg");
    mod.def("length_derivatives", &length_derivatives, "models"_a, "q"_a,
            "per-spring length derivatives: (dl (m, n, 3, 3), d2l (m, n, 3, 3, 3)) of m models at poses (m, n, 3)");
    mod.def("rows", &rows, "model"_a, "q"_a, "exclude"_a,
            "(9, n) rows gx, gy, gp, hxx, hxy, hxp, hyy, hyp, hpp at poses q (n, 3), per pose without spring exclude");
    mod.def("leg_angle", &leg_angle, "model"_a, "q"_a, "leg"_a,
            "(theta (n,), grad (n, 3), hess (n, 3, 3)) of a leg's absolute angle atan2(d_y, d_x) at poses q (n, 3)");
    mod.def("newton", &newton, "model"_a, "q0"_a, "R"_a, "a0x"_a, "a0y"_a, "maxit"_a, "tol"_a,
            "Newton multistart on grad V = 0: (q (n, 3), done (n,))");
    mod.def("newton_points", &newton_points, "model"_a, "q"_a, "leg"_a, "tau"_a, "maxit"_a, "step_abs"_a, "step_rel"_a,
            "g_tol"_a, "full Newton on grad V = 0 from each pose: (q (n, 3), converged (n,))");
    mod.def("damped_newton", &damped_newton, "model"_a, "q"_a, "leg"_a, "tau"_a, "iterations"_a, "max_t"_a,
            "damped Newton under a torque tau at base joint leg: q (n, 3)");
    mod.def("branch_correct", &branch_correct, "model"_a, "kind"_a, "legs"_a, "y_pred"_a, "t"_a, "S"_a, "fscale"_a,
            "pseudo-arclength corrector of a branch: (y (4,), iterations, -1 when it failed)");
    mod.def("polish", &polish, "model"_a, "q"_a, "steps"_a, "guarded Newton polish: (q (n, 3), max |grad V| (n,))");
    mod.def("extended_polish", &extended_polish, "model"_a, "q"_a, "steps"_a, "Newton in long double: q (n, 3)");
    mod.def("collapse_system", &collapse_system, "model"_a, "legs"_a, "v"_a,
            "(F (n, 3), dF/dv (n, 3, 3)) of the collapse coordinates' reduced system");
    mod.def("examine", &examine, "model"_a, "a0x"_a, "a0y"_a, "R"_a, "lo"_a, "hi"_a, "polar"_a, "root_lo"_a, "root_hi"_a,
            "the certificate's tests on boxes: (decided, one root proven, Cartesian hull lo, hi)");
    mod.def("hulls", &hulls, "a0x"_a, "a0y"_a, "lo"_a, "hi"_a, "polar"_a,
            "the Cartesian boxes holding the cover's boxes (polar ones by their hull): (lo, hi)");
    mod.def("root_boxes", &root_boxes, "model"_a, "roots"_a, "half"_a,
            "the largest box root +- half[level] in which Krawczyk proves each root unique: (lo, hi, proven)");
    mod.def("box_derivatives", &box_derivatives, "model"_a, "lo"_a, "hi"_a,
            "interval grad V and hess V (upper triangle) over boxes: (g lo, g hi, h lo, h hi)");
    mod.def("interval_op", &interval_op, "op"_a, "a_lo"_a, "a_hi"_a, "b_lo"_a, "b_hi"_a,
            "one outward-rounded interval operation, elementwise: (lo, hi)");
    mod.def("polar_terms", &polar_terms, "model"_a, "a0x"_a, "a0y"_a, "lo"_a, "hi"_a,
            "over polar boxes: (gradient lo, hi (n, 3), Jacobian lo, hi (n, 3, 3), excluded (n,))");
    mod.def("singular_roots", &singular_roots, "model"_a, "samples"_a,
            "roots of the moment about a collapsed joint on the three curves: (legs, phi, slope, h, F)");
    mod.def("collapse_moment", &collapse_moment, "model"_a, "legs"_a, "phi"_a,
            "on the collapse curves: (moment about B_leg (n,), force of the other springs (n, 2), d moment/dphi (n,))");
    mod.def("motion", &motion, "model"_a, "body"_a, "q"_a, "qd"_a, "u"_a,
            "equations of motion: (q'' (n, 3), power of damping and actuators (n,)) under base-joint torques u (n, 3)");
    mod.def("rk4_segments", &rk4_segments, "model"_a, "body"_a, "X"_a, "ua"_a, "ub"_a, "leg"_a, "h"_a, "sub"_a,
            "classical RK4 over one segment of h s in sub steps, per state, under a torque ramp at one base joint");
    nb::exception<mechsyn::SingularDecoupling>(mod, "SingularDecoupling");
    nb::class_<ComputedTorqueLaw>(mod, "ComputedTorqueLaw",
                                  "law(t, q, qd) -> (u (p), q'' (3)); SingularDecoupling where the decoupling matrix is singular")
        .def("__call__", &ComputedTorqueLaw::operator(), "t"_a, "q"_a, "qd"_a);
    mod.def("computed_torque_law", &make_law, "model"_a, "body"_a, "kind"_a, "legs"_a, "y0"_a, "dy"_a, "angular"_a,
            "duration"_a, "kp"_a, "kd"_a, "the computed-torque law along a quintic from y0 to y0 + dy");
    mod.def("descend", &descend, "model"_a, "q0"_a, "rtol"_a, "atol"_a, "stop"_a, "max_time"_a, "max_steps"_a,
            "the gradient flow from q0 to max |grad V| < stop (Rosenbrock ode23s): (t, path, status, evaluations)");
    mod.def("simulate_motion", &simulate_motion, "model"_a, "body"_a, "y0"_a, "t_end"_a, "t_eval"_a, "rtol"_a, "atol"_a,
            "max_step"_a, "max_evaluations"_a, "floor"_a, "times"_a, "torques"_a,
            "DOP853 of the platform's motion: (t, y, status, t_stop, event, evaluations)");
    mod.def("control_motion", &control_motion, "law"_a, "y0"_a, "t_end"_a, "t_eval"_a, "rtol"_a, "atol"_a,
            "max_evaluations"_a, "floor"_a, "reach"_a, "a0x"_a, "a0y"_a,
            "DOP853 of the closed loop: (t, y, status, t_stop, event, evaluations)");
    mod.def("collapse_newton", &collapse_newton, "model"_a, "legs"_a, "v0"_a, "maxit"_a, "tol"_a,
            "Newton in collapse coordinates (rho, psi, phi): (v (n, 3), done (n,))");
}
