"""Test oracle: vectorised interval arithmetic in numpy with outward rounding (the certificate before the core).

Hand-written because no maintained numpy interval library is available on PyPI that vectorises
over many boxes; only the few operations the spring potential needs are provided.  Every result is
widened outwards by one to four ulp after each arithmetic operation (`_out`), and transcendental results
by a further 4e-16 absolute, so the true value of any expression evaluated on points of the inputs lies
inside the computed interval.
"""

from __future__ import annotations

import math

import numpy as np

_TWO_PI = 2.0 * math.pi


_WIDEN = 2.0**-51  # |x| * 2^-51 is 2 to 4 ulp of a normal x, exactly (a power-of-two scaling)
_TINY = 5e-324  # the smallest subnormal: the step below 0 and in the subnormal range


def _out(lo: np.ndarray, hi: np.ndarray) -> "Iv":
    """[lo, hi] of round-to-nearest results widened outwards so that they hold the exact values.

    A rounded result is within half an ulp of the exact one. x - |x| 2^-51 is at least 2 ulp below x exactly,
    so its rounding (monotonic, and x - 2 ulp is representable) is at least 1 ulp below x; where |x| 2^-51
    underflows (|x| < 2^-970), it rounds to at least 1.5 ulp, and x - _TINY covers x = 0 and subnormals.
    NaN stays NaN (every test treats it as undecided); -inf stays -inf. Four array operations instead
    of np.nextafter, which costs about six times as much per element."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    if lo.ndim == 0 or hi.ndim == 0 or lo.shape != hi.shape:
        return Iv(lo - np.abs(lo) * _WIDEN - _TINY, hi + np.abs(hi) * _WIDEN + _TINY)
    # in place: every caller passes fresh result arrays
    t = np.abs(lo)
    t *= _WIDEN
    t += _TINY
    lo -= t
    np.abs(hi, out=t)
    t *= _WIDEN
    t += _TINY
    hi += t
    return Iv(lo, hi)


class Iv:
    """Arrays of closed intervals [lo, hi]."""

    __slots__ = ("lo", "hi")

    def __init__(self, lo, hi=None):
        self.lo = np.asarray(lo, float)
        self.hi = self.lo if hi is None else np.asarray(hi, float)

    @staticmethod
    def point(x) -> "Iv":
        return Iv(x, x)

    def __add__(self, o):
        o = o if isinstance(o, Iv) else Iv(o)
        return _out(self.lo + o.lo, self.hi + o.hi)

    __radd__ = __add__

    def __sub__(self, o):
        o = o if isinstance(o, Iv) else Iv(o)
        return _out(self.lo - o.hi, self.hi - o.lo)

    def __rsub__(self, o):
        return Iv(o) - self

    def __neg__(self):
        return Iv(-self.hi, -self.lo)

    def __mul__(self, o):
        if not isinstance(o, Iv):
            o = np.asarray(o, float)
            a, b = self.lo * o, self.hi * o
            return _out(np.minimum(a, b), np.maximum(a, b))
        a, b, c, d = self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi
        if np.ndim(a) == 0 or not (np.shape(a) == np.shape(b) == np.shape(c) == np.shape(d)):
            return _out(np.minimum(np.minimum(a, b), np.minimum(c, d)), np.maximum(np.maximum(a, b), np.maximum(c, d)))
        lo = np.minimum(a, b)
        hi = np.maximum(a, b, out=a)
        np.minimum(lo, c, out=lo)
        np.minimum(lo, d, out=lo)
        np.maximum(hi, c, out=hi)
        np.maximum(hi, d, out=hi)
        return _out(lo, hi)

    __rmul__ = __mul__

    def recip(self) -> "Iv":
        """1 / self; the caller guarantees 0 is not inside."""
        return _out(1.0 / self.hi, 1.0 / self.lo)

    def __truediv__(self, o):
        return self * (o.recip() if isinstance(o, Iv) else 1.0 / np.asarray(o, float))

    def sqr(self) -> "Iv":
        a, b = self.lo * self.lo, self.hi * self.hi
        lo = np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(a, b))
        return _out(lo, np.maximum(a, b))

    def sqrt(self) -> "Iv":
        return _out(np.sqrt(np.maximum(self.lo, 0.0)), np.sqrt(np.maximum(self.hi, 0.0)))

    def clip(self, lo: float, hi: float) -> "Iv":
        return Iv(np.clip(self.lo, lo, hi), np.clip(self.hi, lo, hi))

    def contains_zero(self) -> np.ndarray:
        """True unless the interval provably excludes 0 (NaN bounds count as containing it)."""
        return ~((self.lo > 0) | (self.hi < 0))

    def mag(self) -> np.ndarray:
        """max |x| over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    def __getitem__(self, k):
        return Iv(self.lo[k], self.hi[k])


def cos(x: Iv) -> Iv:
    a, b = x.lo, x.hi
    ca, cb = np.cos(a), np.cos(b)
    lo, hi = np.minimum(ca, cb), np.maximum(ca, cb)
    has_max = np.floor(b / _TWO_PI) >= np.ceil(a / _TWO_PI)
    has_min = np.floor((b - math.pi) / _TWO_PI) >= np.ceil((a - math.pi) / _TWO_PI)
    wide = (b - a) >= _TWO_PI
    hi = np.where(has_max | wide, 1.0, hi + 4e-16)
    lo = np.where(has_min | wide, -1.0, lo - 4e-16)
    return Iv(np.maximum(lo, -1.0), np.minimum(hi, 1.0))


def sin(x: Iv) -> Iv:
    return cos(x - math.pi / 2)
