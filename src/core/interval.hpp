// Closed intervals of doubles with outward rounding, for the equilibrium certificate.
//
// Rounding: every operation is computed in the default round-to-nearest mode and its bounds are then
// moved one double outwards (down, up: as std::nextafter). A correctly rounded result lies within half an ulp of the
// exact value, so the widened interval holds it. + - * / and sqrt are correctly rounded by IEEE 754; cos
// and sin are not, so their bounds are widened by two doubles (glibc documents < 1 ulp for both). This needs round-to-nearest, no fast-math and no contraction of a * b + c
// into one FMA across operations (the build passes -ffp-contract=off and never -ffast-math); the entry
// points that evaluate intervals check the rounding mode (require_round_to_nearest) and refuse another.
#pragma once

#include <algorithm>
#include <cfenv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace mechsyn {

inline void require_round_to_nearest() {
    if (std::fegetround() != FE_TONEAREST)
        throw std::runtime_error("interval arithmetic needs the round-to-nearest mode (the FPU is set otherwise)");
}

struct Interval {
    double lo, hi;

    Interval() : lo(0.0), hi(0.0) {}
    Interval(double x) : lo(x), hi(x) {}  // NOLINT: a point converts implicitly, as a number would
    Interval(double a, double b) : lo(a), hi(b) {}

    bool contains_zero() const { return !(lo > 0.0 || hi < 0.0); }  // NaN bounds count as containing it
    double mid() const { return 0.5 * (lo + hi); }
    double mag() const { return std::max(std::fabs(lo), std::fabs(hi)); }
};

// The next double below (above) x, as std::nextafter does, by one step of the bit pattern (a library call to
// nextafter costs several times the arithmetic it widens). NaN stays NaN; -inf (+inf) stays.
inline double step_bits(double x, std::int64_t delta) {
    std::int64_t bits;
    std::memcpy(&bits, &x, sizeof bits);
    bits += delta;
    std::memcpy(&x, &bits, sizeof bits);
    return x;
}

inline double down(double x) {
    if (x != x || x == -std::numeric_limits<double>::infinity()) return x;
    if (x == 0.0) return -std::numeric_limits<double>::denorm_min();
    return step_bits(x, x > 0.0 ? -1 : 1);
}

inline double up(double x) {
    if (x != x || x == std::numeric_limits<double>::infinity()) return x;
    if (x == 0.0) return std::numeric_limits<double>::denorm_min();
    return step_bits(x, x > 0.0 ? 1 : -1);
}
inline Interval outward(double lo, double hi) { return {down(lo), up(hi)}; }

inline Interval operator+(const Interval& a, const Interval& b) { return outward(a.lo + b.lo, a.hi + b.hi); }
inline Interval operator-(const Interval& a, const Interval& b) { return outward(a.lo - b.hi, a.hi - b.lo); }
inline Interval operator-(const Interval& a) { return {-a.hi, -a.lo}; }

inline Interval operator*(const Interval& a, const Interval& b) {
    if (a.lo == a.hi && b.lo == b.hi) {  // two points: one product
        double p = a.lo * b.lo;
        return outward(p, p);
    }
    double p1 = a.lo * b.lo, p2 = a.lo * b.hi, p3 = a.hi * b.lo, p4 = a.hi * b.hi;
    return outward(std::min(std::min(p1, p2), std::min(p3, p4)), std::max(std::max(p1, p2), std::max(p3, p4)));
}

inline Interval recip(const Interval& a) { return outward(1.0 / a.hi, 1.0 / a.lo); }  // caller: 0 not inside

inline Interval operator/(const Interval& a, const Interval& b) { return a * recip(b); }

inline Interval& operator+=(Interval& a, const Interval& b) { return a = a + b; }
inline Interval& operator-=(Interval& a, const Interval& b) { return a = a - b; }

inline Interval sqr(const Interval& a) {
    double p = a.lo * a.lo, q = a.hi * a.hi;
    double lo = (a.lo <= 0.0 && a.hi >= 0.0) ? 0.0 : std::min(p, q);
    Interval r = outward(lo, std::max(p, q));
    if (r.lo < 0.0 && lo == 0.0) r.lo = 0.0;  // a square is never negative
    return r;
}

inline Interval sqrt(const Interval& a) {
    Interval r = outward(std::sqrt(std::max(a.lo, 0.0)), std::sqrt(std::max(a.hi, 0.0)));
    if (r.lo < 0.0) r.lo = 0.0;
    return r;
}

// the intersection with [-1, 1]: a unit vector's component
inline Interval clip_unit(const Interval& a) { return {std::clamp(a.lo, -1.0, 1.0), std::clamp(a.hi, -1.0, 1.0)}; }

// cos and sin: the values at the ends, widened by two doubles each way (glibc documents errors below 1 ulp for
// both), and +-1 where the interval holds an extremum. An end within rounding of an extremum is harmless: the
// function is flat there, and its value rounds to +-1 widened past it, then clamped.
inline Interval trig(double a, double b, double ca, double cb, double max_at) {
    constexpr double two_pi = 6.283185307179586;
    constexpr double pi = 3.141592653589793;
    double lo = down(down(std::min(ca, cb))), hi = up(up(std::max(ca, cb)));
    const bool wide = (b - a) >= two_pi;
    if (wide || std::floor((b - max_at) / two_pi) >= std::ceil((a - max_at) / two_pi)) hi = 1.0;
    if (wide || std::floor((b - max_at - pi) / two_pi) >= std::ceil((a - max_at - pi) / two_pi)) lo = -1.0;
    return {std::max(lo, -1.0), std::min(hi, 1.0)};
}

inline Interval cos(const Interval& x) { return trig(x.lo, x.hi, std::cos(x.lo), std::cos(x.hi), 0.0); }

inline Interval sin(const Interval& x) {
    constexpr double half_pi = 1.5707963267948966;
    return trig(x.lo, x.hi, std::sin(x.lo), std::sin(x.hi), half_pi);
}

// --- the same names for the floating-point types, so that one template serves all three ---------------

inline double sqr(double a) { return a * a; }
inline long double sqr(long double a) { return a * a; }
inline double clip_unit(double a) { return a; }
inline long double clip_unit(long double a) { return a; }

}  // namespace mechsyn
