"""Tangent (Loewner) lower bound of tr(FIM^-1) (3.14) on boxes, sensor by sensor, for the
certified placement solvers (:mod:`~airsurv_opt.solve.placement_global`,
:mod:`~airsurv_opt.solve.placement_global_min`).

The identity behind it: for every symmetric 3x3 H and positive definite F,

    tr(F^-1) - 2 tr(H) + tr(H F H) = || F^{-1/2} - F^{1/2} H ||_F^2 >= 0,          (T)

i.e. tr(F^-1) >= 2 tr(H) - tr(H^2 F) (the tangent plane of the convex map F -> tr(F^-1)
at F = H^-1).  It holds for *any* symmetric H, so H may be computed in floating point
(H = F(c)^-1 at the box centre c); only the right-hand side needs outward rounding.  The
FIM is a sum of per-sensor terms, F = sum_i F_i(x_i) ((3.5)/(3.11)), so with K = H^2

    min_box tr(F^-1) >= 2 tr(H) - sum_i max_{x_i in B_i} tr(K F_i(x_i)),

a sum of two-variable maxima (elevation and azimuth of one sensor) instead of one
(2N-1)-variable bound: the interval overestimation stays per sensor, and the bound is
exact to second order in the box width (the remainder of (T) at the minimiser).

Per sensor, with s = sin(phi) (elevation seen from the target), c^2 = 1 - s^2, azimuth a,
weight w = 1/d^2, and the unit vectors u, v, q of (3.6)/(3.12),
F_i = w u u^T / (c^2 sigma^2) + w v v^T / gamma^2 + q q^T / eta^2 ((3.5b), (3.11b)), and

    tr(K F_i) = P(a) E(s) + Q(s) + R(s) S(a),
    P = K11 sin^2 a + K22 cos^2 a - 2 K12 sin a cos a = m + al cos 2a + be sin 2a,
    m = (K11 + K22)/2, al = (K22 - K11)/2, be = -K12,  S = K13 cos a + K23 sin a,
    E = w/(c^2 sigma^2) - w s^2/gamma^2 - c^2/eta^2,
    Q = 2m (w s^2/gamma^2 + c^2/eta^2) + K33 (w c^2/gamma^2 + s^2/eta^2),
    R = 2 s c (1/eta^2 - w/gamma^2)             (1/eta^2 = 0 for a passive sensor).

Its maximum over a box is bounded above by the smaller of the natural interval extension
and the mean-value form h(centre) + g(B)·(x - centre) (interval gradient g in (s, a));
w is an interval constant or, on boxes where the altitude band ties the distance to the
elevation (minimum-distance model), w = s^2/h^2 with its derivative.  All arithmetic is
the outward-rounded :class:`~airsurv_opt.solve.placement_interval.I`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from airsurv_opt.solve.placement_interval import I, _dn, _up

__all__ = ["SensorBox", "centre_inverse", "float_fim", "inverse_at", "noise_constants", "tangent_bound"]


@dataclass
class SensorBox:
    """One sensor's part of m boxes: ``s`` (I, sin elevation), ``a`` (I azimuth, None for
    sensor 1 at azimuth 0), the weight w = 1/d^2 (``w``: an interval per box, the bound on the
    boxes not ``tied``; where ``tied``, w = s^2 ``ih2`` as a function of s), and the noise
    constants as intervals."""

    s: I
    a: I | None
    w: I
    isig2: I
    igam2: I
    ieta2: I | None
    tied: np.ndarray | None = None
    ih2: I | None = None

    def weight(self, s: I) -> tuple[I, I | None]:
        """w on the elevation interval ``s`` and its s-derivative (None: constant)."""
        if self.tied is None:
            return self.w, None
        tw, dt = s.sqr() * self.ih2, s * self.ih2 * 2.0
        zero = np.zeros_like(self.tied, dtype=float)
        return (I(np.where(self.tied, tw.lo, self.w.lo), np.where(self.tied, tw.hi, self.w.hi)),
                I(np.where(self.tied, dt.lo, zero), np.where(self.tied, dt.hi, zero)))

    def centre(self) -> tuple[np.ndarray, np.ndarray | None, np.ndarray]:
        """Float midpoint (s, a) and its weight (for H)."""
        sc = 0.5 * (self.s.lo + self.s.hi)
        return sc, None if self.a is None else 0.5 * (self.a.lo + self.a.hi), self.weight(I(sc))[0].mid


def noise_constants(sigma: float, gamma: float, eta: float | None) -> tuple[I, I, I | None]:
    """Enclosures of 1/sigma^2, 1/gamma^2, 1/eta^2 (None for a passive sensor)."""
    def inv2(x):
        return I(np.array(x, float)).sqr().recip()
    return inv2(sigma), inv2(gamma), (None if eta is None else inv2(eta))


def float_fim(s: np.ndarray, a: np.ndarray, w: np.ndarray, isig2: np.ndarray, igam2: np.ndarray,
              ieta2: np.ndarray | None) -> np.ndarray:
    """Float FIM (m, 3, 3) of sensors with elevation sines ``s``, azimuths ``a``, weights w = 1/d^2
    (all (m, N)) and per-sensor noise constants (N,): (3.5b)/(3.11b) with (3.6)/(3.12)."""
    c2 = np.maximum(1.0 - s * s, 1e-300)
    c = np.sqrt(c2)
    ca, sa = np.cos(a), np.sin(a)
    z = np.zeros_like(s)
    u = np.stack([-sa, ca, z], axis=-1)
    v = np.stack([-s * ca, -s * sa, c], axis=-1)
    F = np.einsum("mi,mij,mik->mjk", w * isig2 / c2, u, u) + np.einsum("mi,mij,mik->mjk", w * igam2, v, v)
    if ieta2 is not None:
        q = np.stack([c * ca, c * sa, s], axis=-1)
        F = F + np.einsum("mi,mij,mik->mjk", np.broadcast_to(ieta2, s.shape), q, q)
    return F


def inverse_at(F: np.ndarray) -> np.ndarray:
    """Symmetric float H ~ F^-1 per row (zero where F is not safely positive definite);
    any symmetric H gives a valid bound (T), so no rounding control is needed here."""
    H = np.zeros_like(F)
    ev = np.linalg.eigvalsh(F)
    good = np.isfinite(ev).all(axis=1) & (ev[:, 0] > 1e-12 * np.maximum(ev[:, -1], 1e-300))
    if np.any(good):
        H[good] = np.linalg.inv(F[good])
        H[good] = 0.5 * (H[good] + np.swapaxes(H[good], 1, 2))
    return H


def _K(H: np.ndarray) -> dict:
    """Enclosure of K = H^2 (exact float H)."""
    idx = {"11": (0, 0), "22": (1, 1), "33": (2, 2), "12": (0, 1), "13": (0, 2), "23": (1, 2)}
    out = {}
    for k, (j, l) in idx.items():
        acc = None
        for p in range(3):
            t = I(H[:, j, p]) * I(H[:, p, l])
            acc = t if acc is None else acc + t
        out[k] = acc
    return out


def _parts(K: dict, sb: SensorBox, s: I, a: I | None, w: I, dw: I | None, grad: bool):
    """h = tr(K F_i) on intervals (s, a) with weight w (derivative dw), and, if ``grad``,
    its interval partial derivatives (dh/ds, dh/da)."""
    is2, ig2, ie2 = sb.isig2, sb.igam2, sb.ieta2
    m2 = K["11"] + K["22"]  # 2m
    s2 = s.sqr()
    c2 = (s2 * -1.0) + 1.0
    c = c2.sqrt()
    ic2 = c2.recip()
    if a is None:  # azimuth 0: P = K22, S = K13
        P, S, Pd, Sd = K["22"], K["13"], None, None
    else:
        a2 = a * 2.0
        cos2, sin2 = a2.cos(), a2.sin()
        al, be = (K["22"] - K["11"]) * 0.5, -K["12"]
        P = m2 * 0.5 + al * cos2 + be * sin2
        ca, sa = a.cos(), a.sin()
        S = K["13"] * ca + K["23"] * sa
        if grad:
            Pd = be * cos2 * 2.0 - al * sin2 * 2.0
            Sd = K["23"] * ca - K["13"] * sa
    wg = w * ig2
    E = w * is2 * ic2 - wg * s2
    Q = m2 * wg * s2 + K["33"] * wg * c2
    sc = s * c
    Rf = wg * -1.0
    if ie2 is not None:
        E = E - ie2 * c2
        Q = Q + m2 * ie2 * c2 + K["33"] * ie2 * s2
        Rf = Rf + ie2
    R = sc * Rf * 2.0
    h = P * E + Q + R * S
    if not grad:
        return h, None, None
    # d/ds of the s-functions (w' = dw): d(c^2)/ds = -2s, d(1/c^2)/ds = 2s/c^4, d(sc)/ds = (1 - 2 s^2)/c
    two_s = s * 2.0
    dic2 = two_s * ic2.sqr()
    Es = w * is2 * dic2 - wg * two_s
    Qs = m2 * wg * two_s - K["33"] * wg * two_s
    Rs_f = ((s2 * -2.0) + 1.0) * c.recip()
    Rs = Rs_f * Rf * 2.0
    if dw is not None:
        dwg = dw * ig2
        Es = Es + dw * is2 * ic2 - dwg * s2
        Qs = Qs + m2 * dwg * s2 + K["33"] * dwg * c2
        Rs = Rs - sc * dwg * 2.0
    if ie2 is not None:
        Es = Es + ie2 * two_s
        Qs = Qs - m2 * ie2 * two_s + K["33"] * ie2 * two_s
    hs = P * Es + Qs + Rs * S
    ha = None if a is None else Pd * E + R * Sd
    return h, hs, ha


def _upper_centre(g: I, x: I) -> np.ndarray:
    """Centre minimising the upper end of g (x - c) over x (the mirror of Baumann's centre):
    the upper end of x where g >= 0, the lower end where g <= 0, else (g_hi x_hi - g_lo x_lo)/(g_hi - g_lo)."""
    gl = np.where(np.isfinite(g.lo), g.lo, -1.0)
    gh = np.where(np.isfinite(g.hi), g.hi, 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(gl >= 0, x.hi, np.where(gh <= 0, x.lo, (gh * x.hi - gl * x.lo) / (gh - gl)))
    return np.clip(np.where(np.isfinite(c), c, 0.5 * (x.lo + x.hi)), x.lo, x.hi)


def _upper(K: dict, sb: SensorBox):
    """Upper bound of max_box tr(K F_i) and the smears |dh/dx| * width in (s, a)."""
    w, dw = sb.weight(sb.s)
    h, hs, ha = _parts(K, sb, sb.s, sb.a, w, dw, True)
    sc = _upper_centre(hs, sb.s)
    ac = None if sb.a is None else _upper_centre(ha, sb.a)
    sI = I(sc)
    hc, _, _ = _parts(K, sb, sI, None if ac is None else I(ac), sb.weight(sI)[0], None, False)
    mv = hc + hs * (sb.s - sI)
    if sb.a is not None:
        mv = mv + ha * (sb.a - I(ac))
    up = np.minimum(h.hi, mv.hi)
    up = np.where(np.isnan(up), np.inf, up)

    def smear(g, x):
        with np.errstate(invalid="ignore"):
            v = np.maximum(np.abs(g.lo), np.abs(g.hi)) * (x.hi - x.lo)
        return np.where(np.isnan(v), np.inf, v)

    return up, smear(hs, sb.s), (None if sb.a is None else smear(ha, sb.a))


def centre_inverse(sensors: list[SensorBox], consts: tuple) -> np.ndarray:
    """H = F(midpoint)^-1 per box (float; see :func:`inverse_at`); ``consts``: the float
    per-sensor (1/sigma^2, 1/gamma^2, 1/eta^2 or None) of :func:`float_fim`."""
    cs = [sb.centre() for sb in sensors]
    S = np.stack([c[0] for c in cs], axis=1)
    A = np.stack([np.zeros_like(cs[0][0]) if c[1] is None else c[1] for c in cs], axis=1)
    W = np.stack([np.broadcast_to(c[2], c[0].shape) for c in cs], axis=1)
    return inverse_at(float_fim(S, A, W, *consts))


def tangent_bound(H: np.ndarray, sensors: list[SensorBox]) -> tuple[np.ndarray, list, list]:
    """Lower bound of tr(F^-1) on every box (rows) by (T) with H and its optimal multiple
    (below), with the per-sensor smears in s and a (for the branching rule)."""
    K = _K(H)
    tr = (I(H[:, 0, 0]) + I(H[:, 1, 1]) + I(H[:, 2, 2])).lo
    ss, sa = [], []
    tot = np.zeros(H.shape[0])
    for sb in sensors:
        up, sms, sma = _upper(K, sb)
        tot = _up(tot + up)
        ss.append(sms)
        sa.append(sma)
    # (T) with lam H for every lam > 0: 2 lam tr(H) - lam^2 U; at lam = tr(H)/U it is tr(H)^2/U
    # (>= 2 tr(H) - U), which also keeps the bound when F(centre) is nearly singular
    lb = _dn(tr * 2.0 - tot)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        scaled = (I(tr).sqr() * I(tot).recip()).lo
    lb = np.where((tr > 0) & (tot > 0) & np.isfinite(tot), np.maximum(lb, scaled), lb)
    return np.where(np.isnan(lb), -np.inf, lb), ss, sa
