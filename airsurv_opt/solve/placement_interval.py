"""Outward-rounded interval arithmetic and forward-mode interval gradients, vectorised
over many boxes (numpy arrays of lower/upper ends), for the verified branch-and-bound
of the certified placement solvers (:mod:`airsurv_opt.solve.interval_bnb`).

Every elementary result is widened outward by at least one ulp per end, two for
sin/cos/sqrt, which covers the rounding error of IEEE arithmetic and of the libm
functions numpy calls (accurate to < 1 ulp).  The widening is x -/+ (|x| p 2^-52 +
p 2^-1074) (:func:`_dn`, :func:`_up`), four times cheaper than ``numpy.nextafter``
and never less than it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

_PI2 = 2 * math.pi


_MAX = float(np.finfo(float).max)


def _step(k):
    """(relative, absolute) outward step covering k ulps: a power of two p >= k times
    (2^-52, 2^-1074).  For a float x, k ulps of x are at most k |x| 2^-52 (normal x) or
    k 2^-1074 (subnormal x), and rounding is monotone, so fl(x - (fl(|x| p 2^-52) + p 2^-1074))
    is at or below the k-th float below x (nextafter applied k times)."""
    p = float(1 << (k - 1).bit_length())
    return p * 2.0**-52, p * 2.0**-1074


def _dn(x, k=1):
    """At least k floats below x (+inf becomes the largest float, as nextafter gives)."""
    rel, ab = _step(k)
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        return np.minimum(np.fmin(x - (np.abs(x) * rel + ab), x), _MAX)


def _up(x, k=1):
    """At least k floats above x (-inf becomes the most negative float)."""
    rel, ab = _step(k)
    x = np.asarray(x, dtype=float)
    with np.errstate(invalid="ignore", over="ignore"):
        return np.maximum(np.fmax(x + (np.abs(x) * rel + ab), x), -_MAX)


class I:
    """Interval [lo, hi] (arrays, one entry per box)."""

    __slots__ = ("lo", "hi")

    def __init__(self, lo, hi=None):
        self.lo = np.asarray(lo, dtype=float)
        self.hi = self.lo if hi is None else np.asarray(hi, dtype=float)

    @staticmethod
    def of(x: I | float | np.ndarray) -> I:
        return x if isinstance(x, I) else I(x, x)

    def __add__(self, o):
        if isinstance(o, (int, float)):
            return I(_dn(self.lo + o), _up(self.hi + o))
        return I(_dn(self.lo + o.lo), _up(self.hi + o.hi))

    __radd__ = __add__

    def __neg__(self):
        return I(-self.hi, -self.lo)

    def __sub__(self, o):
        return self + (-o if isinstance(o, I) else -o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, (int, float)):
            if o >= 0:
                return I(_dn(self.lo * o), _up(self.hi * o))
            return I(_dn(self.hi * o), _up(self.lo * o))
        with np.errstate(invalid="ignore"):
            p = np.stack([self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi])
        p = np.where(np.isnan(p), 0.0, p)
        return I(_dn(p.min(axis=0)), _up(p.max(axis=0)))

    __rmul__ = __mul__

    def sqr(self) -> I:
        lo2, hi2 = self.lo * self.lo, self.hi * self.hi
        lo = np.where(self.lo >= 0, lo2, np.where(self.hi <= 0, hi2, 0.0))
        hi = np.maximum(lo2, hi2)
        return I(np.maximum(_dn(lo), 0.0), _up(hi))

    def recip(self) -> I:
        pos = (self.lo > 0) | (self.hi < 0)
        with np.errstate(divide="ignore"):
            lo = np.where(pos, _dn(1.0 / np.where(pos, self.hi, 1.0)), -np.inf)
            hi = np.where(pos, _up(1.0 / np.where(pos, self.lo, 1.0)), np.inf)
        return I(lo, hi)

    def __truediv__(self, o):
        if isinstance(o, (int, float)):
            if o == 0:
                return I(np.full_like(self.lo, -np.inf), np.full_like(self.hi, np.inf))
            return self * I(np.array(float(o))).recip()  # 1/o enclosed, not rounded
        return self * o.recip()

    def __rtruediv__(self, o):
        return self.recip() * o

    def sqrt(self) -> I:
        return I(np.maximum(_dn(np.sqrt(np.maximum(self.lo, 0.0)), 2), 0.0), _up(np.sqrt(np.maximum(self.hi, 0.0)), 2))

    def cos(self) -> I:
        lo, hi = self.lo, self.hi
        cl, ch = np.cos(lo), np.cos(hi)
        vlo, vhi = np.minimum(cl, ch), np.maximum(cl, ch)
        # a maximum (2k pi) or minimum ((2k+1) pi) inside [lo, hi]?
        kmax = np.ceil(lo / _PI2 - 1e-15) <= np.floor(hi / _PI2 + 1e-15)
        kmin = np.ceil((lo - math.pi) / _PI2 - 1e-15) <= np.floor((hi - math.pi) / _PI2 + 1e-15)
        wide = (hi - lo) >= _PI2
        vhi = np.where(kmax | wide, 1.0, _up(vhi, 2))
        vlo = np.where(kmin | wide, -1.0, _dn(vlo, 2))
        return I(np.maximum(vlo, -1.0), np.minimum(vhi, 1.0))

    def sin(self) -> I:
        # sin x = cos(x - pi/2); float(pi/2) is off by < 1e-16, covered by the 1e-15 widening
        c = (self - math.pi / 2).cos()
        return I(np.maximum(c.lo - 1e-15, -1.0), np.minimum(c.hi + 1e-15, 1.0))

    @property
    def mid(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)


class G:
    """Interval value with an interval gradient (forward mode) over ``nv`` variables."""

    __slots__ = ("v", "d")

    def __init__(self, v: I, d: list):
        self.v, self.d = v, d

    @staticmethod
    def var(lo: np.ndarray, hi: np.ndarray, k: int, nv: int) -> G:
        z = np.zeros_like(np.asarray(lo, float))
        return G(I(lo, hi), [I(z + (1.0 if j == k else 0.0)) for j in range(nv)])

    @staticmethod
    def const(c: float | np.ndarray, like: G) -> G:
        z = np.zeros_like(like.v.lo)
        return G(I(z + c), [I(z) for _ in like.d])

    def __add__(self, o):
        if isinstance(o, (int, float)):
            return G(self.v + o, self.d)
        return G(self.v + o.v, [a + b for a, b in zip(self.d, o.d)])

    __radd__ = __add__

    def __neg__(self):
        return G(-self.v, [-a for a in self.d])

    def __sub__(self, o):
        return self + (-o)

    def __rsub__(self, o):
        return (-self) + o

    def __mul__(self, o):
        if isinstance(o, (int, float)):
            return G(self.v * o, [a * o for a in self.d])
        if isinstance(o, I):  # a constant interval (zero gradient)
            return G(self.v * o, [a * o for a in self.d])
        return G(self.v * o.v, [a * o.v + self.v * b for a, b in zip(self.d, o.d)])

    __rmul__ = __mul__

    def sqr(self) -> G:
        two_v = self.v * 2.0
        return G(self.v.sqr(), [a * two_v for a in self.d])

    def recip(self) -> G:
        r = self.v.recip()
        mr2 = -(r.sqr())
        return G(r, [a * mr2 for a in self.d])

    def __truediv__(self, o):
        if isinstance(o, (int, float)):
            return self * I(np.array(float(o))).recip()  # 1/o enclosed, not rounded
        return self * o.recip()

    def __rtruediv__(self, o):
        return self.recip() * o

    def sqrt(self) -> G:
        s = self.v.sqrt()
        h = (s * 2.0).recip()
        return G(s, [a * h for a in self.d])

    def cos(self) -> G:
        ms = -(self.v.sin())
        return G(self.v.cos(), [a * ms for a in self.d])

    def sin(self) -> G:
        c = self.v.cos()
        return G(self.v.sin(), [a * c for a in self.d])


class F:
    """Plain float arrays with the same method names (incumbent evaluation)."""

    __slots__ = ("x",)

    def __init__(self, x):
        self.x = np.asarray(x, float)

    def _w(self, o):
        return o.x if isinstance(o, F) else o

    def __add__(self, o):
        return F(self.x + self._w(o))

    __radd__ = __add__

    def __neg__(self):
        return F(-self.x)

    def __sub__(self, o):
        return F(self.x - self._w(o))

    def __rsub__(self, o):
        return F(self._w(o) - self.x)

    def __mul__(self, o):
        return F(self.x * self._w(o))

    __rmul__ = __mul__

    def __truediv__(self, o):
        with np.errstate(divide="ignore", invalid="ignore"):
            return F(self.x / self._w(o))

    def __rtruediv__(self, o):
        with np.errstate(divide="ignore", invalid="ignore"):
            return F(self._w(o) / self.x)

    def sqr(self) -> F:
        return F(self.x * self.x)

    def sqrt(self) -> F:
        return F(np.sqrt(np.maximum(self.x, 0.0)))

    def cos(self) -> F:
        return F(np.cos(self.x))

    def sin(self) -> F:
        return F(np.sin(self.x))

    def recip(self) -> F:
        return 1.0 / self


def baumann_centre(grads: Sequence[I], lo: np.ndarray, hi: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Per-coordinate centre of the mean-value form that maximises its lower bound
    (Baumann's optimal centre) from interval gradients ``grads`` (one :class:`I` per
    coordinate) on boxes [lo, hi]; ``fallback`` where the gradient is unbounded."""
    cb = np.array(fallback, dtype=float, copy=True)
    for k, g in enumerate(grads):
        gl = np.where(np.isfinite(g.lo), g.lo, -1.0)
        gh = np.where(np.isfinite(g.hi), g.hi, 1.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            ck = np.where(gl >= 0, lo[:, k], np.where(gh <= 0, hi[:, k], (gh * lo[:, k] - gl * hi[:, k]) / (gh - gl)))
        cb[:, k] = np.where(np.isfinite(ck), np.clip(ck, lo[:, k], hi[:, k]), cb[:, k])
    return cb


def mean_value_lower(value_lo: np.ndarray, grads: Sequence[I], lo: np.ndarray, hi: np.ndarray,
                     centre: np.ndarray) -> np.ndarray:
    """Lower end of the mean-value form f(c) + sum_k g_k [lo_k - c_k, hi_k - c_k], given
    the lower end ``value_lo`` of f at the centre; rounded outward once per term."""
    mv = np.array(value_lo, dtype=float, copy=True)
    for k, g in enumerate(grads):
        a, b = lo[:, k] - centre[:, k], hi[:, k] - centre[:, k]
        with np.errstate(invalid="ignore"):
            t = np.stack([g.lo * a, g.lo * b, g.hi * a, g.hi * b])
        t = np.where(np.isnan(t), 0.0, t)
        mv = mv + t.min(axis=0)
    return _dn(mv, 2 * len(grads) + 2)


def bisect(lo: np.ndarray, hi: np.ndarray, dim: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Halve every box [lo, hi] (rows) along its coordinate ``dim``: the lower halves,
    then the upper halves, as (lo, hi) arrays of twice the rows."""
    r = np.arange(lo.shape[0])
    mid = 0.5 * (lo[r, dim] + hi[r, dim])
    hi_a, lo_b = hi.copy(), lo.copy()
    hi_a[r, dim] = mid
    lo_b[r, dim] = mid
    return np.concatenate([lo, lo_b]), np.concatenate([hi_a, hi])
