"""Certified global optimum of the placement problem with a MINIMUM sensor-to-target
distance (3.17), d_i >= d_min (Examples 4, 5, 9 and §3.6.6), by a verified interval
branch-and-bound.  Called by :func:`airsurv_opt.solve.placement_global.solve_global`
when the instance has ``d_target_min`` instead of a fixed ``d_target``.

Variables (SI).  Each sensor is described by its direction from the target and its
distance: s_i = sin(phi_i) (elevation, seen from the target), alpha_i (azimuth around
the target) and the inverse distance t_i = d_min / d_i in (0, 1].  The substitution
t = d_min/d makes the unbounded distance range [d_min, inf) the compact [0, 1]
(t = 0 is a sensor at infinity; the box closure only adds limit points, so a lower
bound over it is still a lower bound of the infimum).  In these variables

  * (3.17)  d_i >= d_min          <=>  t_i <= 1;
  * (3.15)  h_lo <= z_i <= h_hi   <=>  h_lo t_i <= d_min s_i <= h_hi t_i   (z_i = d_min s_i / t_i,
            relative to the target; linear in (s_i, t_i), enforced by exact interval
            propagation on each box);
  * (3.18)/(3.19) with Q_ij = (t_i - t_j)^2 + 2 t_i t_j (1 - cos psi_ij), where
            1 - cos psi_ij = ((s_i - s_j)^2 + (c_i - c_j)^2)/2 + 2 c_i c_j sin^2((alpha_i - alpha_j)/2),
            c = cos(phi) = sqrt(1 - s^2):   ||s_i - s_j||^2 = d_min^2 Q_ij / (t_i t_j)^2,
            so (3.18) <=> d_min^2 Q_ij - d_ss_min^2 (t_i t_j)^2 >= 0 and
            (3.19) <=> d_min^2 Q_ij - d_ss_max^2 (t_i t_j)^2 <= 0 (polynomials, every
            term of Q non-negative: a tight interval form); boxes that violate one for
            sure are discarded.

Monotonicity in the distance (the fact that makes this cheap).  For a fixed direction
(theta_i, phi_i) sensor i contributes, by (3.5b)/(3.7)/(3.8) and (3.11b)/(3.13),

    Phi^(i)(d_i) = (1/d_i^2) M_i + R_i,
    M_i = u_i u_i^T / (sigma_i^2 cos^2 phi_i) + v_i v_i^T / gamma_i^2,   R_i = q_i q_i^T / eta_i^2
    (R_i = 0 for a passive sensor),

with u_i, v_i, q_i of (3.6)/(3.12) depending on the direction only.  M_i and R_i are
sums of outer products with positive weights, hence positive semidefinite, and the
range term R_i does not depend on d_i.  For d_i <= d_i':
Phi(d_i) - Phi(d_i') = (1/d_i^2 - 1/d_i'^2) M_i >= 0 in the Loewner order.  For
positive definite F >= G, G^-1 >= F^-1, so tr(F^-1) <= tr(G^-1) (and tr(G^-1) = +inf
when G is singular).  Hence for fixed directions the objective (3.14) is
non-decreasing in every d_i, i.e. non-increasing in every t_i.  (Tested numerically
in tests/test_placement_min_distance.py.)

Lower bound on a box B = S x A x T: the tangent bound (T) of
:mod:`~airsurv_opt.solve.placement_tangent`, tr(F^-1) >= 2 tr(H) - sum_i max tr(H^2 F_i)
with H = F(midpoint)^-1 and its optimal multiple.  Per sensor
tr(H^2 F_i) = w_i tr(H^2 M_i) + tr(H^2 R_i) with tr(H^2 M_i) >= 0, so its maximum over
the feasible points of B is at most its maximum over S_i x A_i with w_i = 1/d_i^2
replaced by an upper bound valid at every feasible point of the box — the same
monotonicity as above, whether or not the point is feasible.  Two such bounds:
w_i <= (t_i^hi)^2/d_min^2, and where (3.15) caps the distance from below along the
direction (h_lo > 0, or h_hi < 0: |z| = d |s| >= |h|), w_i <= s_i^2/h^2, the sensor on
the altitude plane (used, as a function of s_i, on the boxes where it is the smaller
on the whole box).  The propagation ties t_i^hi to s_i: with h_lo > 0 the smallest
feasible distance along a direction is max(d_min, h_lo / sin phi), i.e.
t_i <= min(1, d_min s_i^hi / h_lo), so as the s-boxes shrink the bound tends to the
optimal distance along each direction.  The constants (1/sigma^2, 1/d_min^2, 1/h^2)
are enclosed as intervals of the floats the evaluator uses.

When do the t_i have to be branched?  Only if a sensor-to-sensor constraint
(3.18)/(3.19) can bind, i.e. the optimal d_i along a direction is not the smallest
altitude-feasible one.  Boxes on which (3.18)/(3.19) hold for sure never need it
(the frozen t^hi is the best feasible distance); on the others the widest t-side is
bisected when it is wider (relative to its range) than every (s, alpha)-side, so the
bound converges there too.  Other boxes are split on the (s, alpha) coordinate of
largest smear |dh_i/dx_k| w_k of the per-sensor terms.

Symmetry breaking as in the fixed-distance solver: alpha_1 = 0 (rotation about the
target's vertical axis), alpha_2 in [0, pi] (reflection), and for identical sensors
s_1 <= ... <= s_N (sensor order; propagated into the boxes).  Not handled: (3.16)
equal altitudes together with a minimum distance (ParameterError).  As in the
fixed-distance solver, |sin phi| <= 1 - 1e-6 (the azimuth (3.3) is undefined
straight above/below the target, the thesis's phi != ±90° condition); in Examples
4, 5, 9 and §3.6.6 the pole is out of reach anyway (h_max < d_min).

Incumbents: the IPOPT multistart's answer and, per processed box, the centre of
(S, A) with each t_i at the largest altitude-feasible value in the box, if it passes
every constraint.  The search itself (gap test, reported bound, limits) is
:func:`airsurv_opt.solve.interval_bnb.branch_and_bound`; a box that shrinks to zero
width without being closed by the gap test leaves a search without incumbent
undecided (``time_limit``) rather than ``infeasible``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation.fim import trace_inv_fim
from airsurv_opt.instances.placement import PlacementInstance
from airsurv_opt.solve.interval_bnb import Boxes, branch_and_bound, certified_result, local_incumbent
from airsurv_opt.solve.placement_interval import G, I, _dn, _up
from airsurv_opt.solve.placement_tangent import SensorBox, centre_inverse, noise_constants, tangent_bound

if TYPE_CHECKING:
    from airsurv_opt.result import Result

#: |sin(elevation)| bound (pole excluded), as the fixed-distance solver's 1 - 1e-6
POLE = 1.0 - 1e-6
#: feasibility tolerance of the incumbent check (m); the evaluator's is 1e-6 m
_TOL = 1e-7


class MinDistanceModel:
    """Reduced variables x = (s_1..s_N, alpha_2..alpha_N, t_1..t_N); see module docstring."""

    def __init__(self, inst: PlacementInstance, symmetry: bool = True):
        if inst.d_target_min is None:
            raise ParameterError("global (minimum distance): the instance has a fixed d_target, not d_target_min")
        n = self.n = inst.n_sensors
        if inst.equal_altitude and n > 1:
            raise ParameterError(
                "global: equal altitudes (3.16) together with a minimum sensor-to-target distance are not "
                "supported by the certified solver; use the local solver"
            )
        self.inst = inst
        self.dm = float(inst.d_target_min)
        self.target = np.asarray(inst.target, float)
        tz = float(inst.target[2])
        self.hlo = [h - tz for h in inst.h_min]  # relative altitude band (3.15)
        self.hhi = [h - tz for h in inst.h_max]
        self.nb = 2 * n - 1  # variables of the bounding function (s, alpha)
        self.nv = 3 * n - 1
        self.ti = [2 * n - 1 + i for i in range(n)]  # index of t_i
        alo = ([0.0] + [-math.pi] * (n - 2)) if n >= 2 else []
        ahi = [math.pi] * (n - 1)
        if not symmetry and n >= 2:
            alo = [-math.pi] * (n - 1)
        self.lo0 = np.array([-POLE] * n + alo + [0.0] * n, float)
        self.hi0 = np.array([POLE] * n + ahi + [1.0] * n, float)
        self.order = symmetry and inst.identical_sensors() and n > 1
        sigma, gamma, eta = inst.noise()
        self.sigma, self.gamma, self.eta = sigma, gamma, eta
        self.isig2 = [1.0 / (x * x) for x in sigma]
        self.igam2 = [1.0 / (x * x) for x in gamma]
        self.ieta2 = None if eta is None else [1.0 / (x * x) for x in eta]
        self.inv_dm2 = 1.0 / (self.dm * self.dm)
        self.dm2 = self.dm * self.dm
        self.dmin2 = inst.d_ss_min**2
        self.dmax2 = None if inst.d_ss_max is None else inst.d_ss_max**2
        self.inv_dm2I = I(np.array(self.dm)).sqr().recip()
        self.consts = [noise_constants(sigma[i], gamma[i], None if eta is None else eta[i]) for i in range(n)]
        self.fconsts = (np.array(self.isig2), np.array(self.igam2), None if eta is None else np.array(self.ieta2))

    # ------------------------------------------------------------------ propagation
    def propagate(self, lo: np.ndarray, hi: np.ndarray, rounds: int = 2) -> np.ndarray:
        """Narrow boxes (m, nv) in place by (3.15) in the form h_lo t <= d_min s <= h_hi t and
        by the order s_1 <= ... <= s_N; returns the mask of non-empty boxes.  Every bound is
        rounded outward, so no feasible point is removed."""
        dm = self.dm
        n = self.n
        for _ in range(rounds):
            for i in range(n):
                a, b = self.hlo[i], self.hhi[i]
                k = self.ti[i]
                tl, th = lo[:, k], hi[:, k]
                # s: d_min s >= a t for some t, d_min s <= b t for some t
                s_lower = (a * (tl if a > 0 else th)) / dm
                s_upper = (b * (th if b > 0 else tl)) / dm
                lo[:, i] = np.maximum(lo[:, i], _dn(s_lower, 2))
                hi[:, i] = np.minimum(hi[:, i], _up(s_upper, 2))
                sl, sh = lo[:, i], hi[:, i]
                if a > 0:  # t <= d_min s / a
                    hi[:, k] = np.minimum(hi[:, k], _up(dm * sh / a, 2))
                elif a < 0:  # t >= d_min s / a (a < 0)
                    lo[:, k] = np.maximum(lo[:, k], _dn(dm * sh / a, 2))
                if b > 0:  # t >= d_min s / b
                    lo[:, k] = np.maximum(lo[:, k], _dn(dm * sl / b, 2))
                elif b < 0:  # t <= d_min s / b (b < 0)
                    hi[:, k] = np.minimum(hi[:, k], _up(dm * sl / b, 2))
            if self.order:
                for i in range(n - 1):
                    lo[:, i + 1] = np.maximum(lo[:, i + 1], lo[:, i])
                for i in range(n - 2, -1, -1):
                    hi[:, i] = np.minimum(hi[:, i], hi[:, i + 1])
        return np.all(lo <= hi, axis=1)

    # ------------------------------------------------------------------ objective
    def objective(self, S: Sequence[G] | Sequence[I], A: Sequence[G] | Sequence[I],
                  W: Sequence[G | I]) -> tuple[G | I, tuple[G | I, G | I, G | I], G | I]:
        """tr(FIM^-1) (3.14) via tr(adj F)/det F in any arithmetic.

        ``S``: s_i per sensor, ``A``: alpha_2..alpha_N, ``W``: w_i = t_i^2 / d_min^2 = 1/d_i^2
        (constants of the same arithmetic, or intervals when S is a G).  Per sensor, from
        (3.5b)/(3.11b) with c^2 = 1 - s^2 and the sensor's horizontal direction (cos a, sin a):
          xx = Az sin^2 a + BC cos^2 a, yy = Az cos^2 a + BC sin^2 a, xy = (BC - Az) sin(2a)/2,
          zz = w c^2/gamma^2 + s^2/eta^2, xz = X cos a, yz = X sin a,
        Az = w/(c^2 sigma^2) (azimuth term (3.7)), BC = w s^2/gamma^2 + c^2/eta^2,
        X = s c (1/eta^2 - w/gamma^2) (elevation (3.8) and range (3.13) terms)."""
        acc = None
        for i in range(self.n):
            s, w = S[i], W[i]
            ss = s.sqr()
            cc = (ss * -1.0) + 1.0  # cos^2 phi
            Az = cc.recip() * w * self.isig2[i]  # (3.7)
            BC = ss * w * self.igam2[i]  # (3.8)
            zz = cc * w * self.igam2[i]
            sc = s * cc.sqrt()
            if self.ieta2 is not None:  # (3.13), independent of d
                BC = BC + cc * self.ieta2[i]
                zz = zz + ss * self.ieta2[i]
                X = sc * (w * (-self.igam2[i]) + self.ieta2[i])
            else:
                X = sc * w * (-self.igam2[i])
            if i == 0:  # alpha_1 = 0
                terms = [BC, Az, zz, None, X, None]
            else:
                a = A[i - 1]
                sn, cs = a.sin(), a.cos()
                s2, c2 = sn.sqr(), cs.sqr()
                terms = [Az * s2 + BC * c2, Az * c2 + BC * s2, zz, (BC - Az) * ((a * 2.0).sin() * 0.5), X * cs, X * sn]
            if acc is None:
                acc = terms
            else:
                acc = [u if t is None else (t if u is None else u + t) for u, t in zip(acc, terms)]
        a, b, c, d, e, f = acc
        if d is None:  # single sensor: the FIM has zero off-diagonals in xy, yz
            d = (a * 0.0)
        if f is None:
            f = (a * 0.0)
        m1 = b * c - f.sqr()
        m2 = a * c - e.sqr()
        m3 = a * b - d.sqr()
        det = a * m1 - d * (d * c - e * f) + e * (d * f - b * e)
        return (m1 + m2 + m3) / det, (a, b, c), det

    def tangent_sensor(self, i: int, lo: np.ndarray, hi: np.ndarray) -> SensorBox:
        """Sensor i's part of the boxes for the tangent bound, with a weight w >= 1/d_i^2 valid at
        every feasible point, as in :meth:`weights`: (t_i^hi)^2/d_min^2, or s_i^2/h^2 where the
        altitude band caps the distance along the direction on the whole box."""
        k = self.ti[i]
        s = I(lo[:, i], hi[:, i])
        a = None if i == 0 else I(lo[:, self.n + i - 1], hi[:, self.n + i - 1])
        const = I(hi[:, k]).sqr() * self.inv_dm2I
        lo_h, hi_h = self.hlo[i], self.hhi[i]
        h = lo_h if lo_h > 0 else (hi_h if hi_h < 0 else None)
        if h is None:
            return SensorBox(s, a, const, *self.consts[i])
        send = hi[:, i] if h > 0 else lo[:, i]
        tied = hi[:, k] >= self.dm * send / h  # the cap d_min s/h, not the branching, sets t^hi
        return SensorBox(s, a, const, *self.consts[i], tied=tied, ih2=I(np.array(h, float)).sqr().recip())

    # ------------------------------------------------------------------ geometry
    def positions(self, s: np.ndarray, al: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Positions (m, n, 3) from arrays s (m, n), alpha (m, n) (alpha_1 included), t (m, n)."""
        d = self.dm / t
        c = np.sqrt(np.maximum(1.0 - s * s, 0.0))
        return self.target + np.stack([d * c * np.cos(al), d * c * np.sin(al), d * s], axis=-1)

    def best_t(self, s: np.ndarray, tlo: np.ndarray, thi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Largest t in [tlo, thi] satisfying (3.15) for the elevation s (arrays (m, n)), and
        whether such a t > 0 exists."""
        dm = self.dm
        t_hi = np.minimum(thi, 1.0)
        t_lo = tlo.copy()
        ok = np.ones(s.shape, bool)
        for i in range(self.n):
            a, b = self.hlo[i], self.hhi[i]
            si = s[:, i]
            if a > 0:
                t_hi[:, i] = np.minimum(t_hi[:, i], dm * si / a)
            elif a < 0:
                t_lo[:, i] = np.maximum(t_lo[:, i], dm * si / a)
            else:
                ok[:, i] &= si >= 0
            if b > 0:
                t_lo[:, i] = np.maximum(t_lo[:, i], dm * si / b)
            elif b < 0:
                t_hi[:, i] = np.minimum(t_hi[:, i], dm * si / b)
            else:
                ok[:, i] &= si <= 0
        ok &= (t_hi >= t_lo) & (t_hi > 0)
        return t_hi, np.all(ok, axis=1)

    def feasible_points(self, P: np.ndarray) -> np.ndarray:
        """Constraint check of positions (m, n, 3) with tolerance _TOL (the evaluator re-checks)."""
        rel = P - self.target
        z = rel[..., 2]
        d = np.linalg.norm(rel, axis=-1)
        ok = np.all((z >= np.array(self.hlo) - _TOL) & (z <= np.array(self.hhi) + _TOL), axis=1)
        ok &= np.all(d >= self.dm - _TOL, axis=1)
        rho2 = rel[..., 0] ** 2 + rel[..., 1] ** 2
        ok &= np.all(rho2 > 0, axis=1)
        for i in range(self.n):
            for j in range(i + 1, self.n):
                dij = np.linalg.norm(P[:, i] - P[:, j], axis=-1)
                ok &= dij >= self.inst.d_ss_min - _TOL
                if self.inst.d_ss_max is not None:
                    ok &= dij <= self.inst.d_ss_max + _TOL
        return ok

    def values(self, P: np.ndarray) -> np.ndarray:
        return trace_inv_fim(P, self.sigma, self.gamma, self.eta, tuple(self.target))  # (3.14)

    # ------------------------------------------------------------------ constraints
    def pair_class(self, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
        """Per box, for (3.18)/(3.19): 0 violated for sure, 1 satisfied for sure, 2 undetermined."""
        n = self.n
        m = lo.shape[0]
        surely = np.ones(m, bool)
        never = np.zeros(m, bool)
        if n < 2 or (self.dmin2 <= 0 and self.dmax2 is None):
            return np.ones(m, int)
        S = [I(lo[:, i], hi[:, i]) for i in range(n)]
        Al = [None] + [I(lo[:, n + i - 1], hi[:, n + i - 1]) for i in range(1, n)]
        T = [I(lo[:, k], hi[:, k]) for k in self.ti]
        C = [((x.sqr() * -1.0) + 1.0).sqrt() for x in S]
        for i in range(n):
            for j in range(i + 1, n):
                dA = Al[j] if i == 0 else Al[j] - Al[i]
                h = (dA * 0.5).sin().sqr()  # sin^2(dalpha/2)
                om = ((S[i] - S[j]).sqr() + (C[i] - C[j]).sqr()) * 0.5 + C[i] * C[j] * h * 2.0  # 1 - cos psi
                tt = T[i] * T[j]
                Q = (T[i] - T[j]).sqr() + tt * om * 2.0
                tt2 = tt.sqr()
                if self.dmin2 > 0:
                    Pm = Q * self.dm2 - tt2 * self.dmin2  # (3.18): >= 0
                    surely &= Pm.lo >= 0
                    never |= Pm.hi < 0
                if self.dmax2 is not None:
                    Px = Q * self.dm2 - tt2 * self.dmax2  # (3.19): <= 0
                    surely &= Px.hi <= 0
                    never |= Px.lo > 0
        return np.where(never, 0, np.where(surely, 1, 2))

    def reduce(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(s, alpha, t) of a configuration, rotated/reflected/reordered into the domain."""
        rel = np.asarray(positions, float) - self.target
        d = np.linalg.norm(rel, axis=1)
        s = rel[:, 2] / d
        if self.order:
            idx = np.argsort(s, kind="stable")
            rel, d, s = rel[idx], d[idx], s[idx]
        az = np.arctan2(rel[:, 1], rel[:, 0])
        az = (az - az[0] + math.pi) % (2 * math.pi) - math.pi
        if self.n >= 2 and az[1] < 0:
            az = -az
        return s, az, self.dm / d


def _tangent(mod: MinDistanceModel, lo, hi):
    """Tangent bound (T) of :mod:`~airsurv_opt.solve.placement_tangent` with H = F(centre)^-1, the
    weights of :meth:`MinDistanceModel.tangent_sensor`, and the smears in (s, alpha)."""
    n, m = mod.n, lo.shape[0]
    sbs = [mod.tangent_sensor(i, lo, hi) for i in range(n)]
    lb, ss, sa = tangent_bound(centre_inverse(sbs, mod.fconsts), sbs)
    sm = np.zeros((m, mod.nb))
    for i in range(n):
        sm[:, i] = ss[i]
        if i > 0:
            sm[:, n + i - 1] = sa[i]
    return lb, sm


def _bounds(mod: MinDistanceModel, lo, hi, pcls):
    """Lower bounds (valid for every feasible point of each box), centres and branching coordinates."""
    nb = mod.nb
    m = lo.shape[0]
    cb = 0.5 * (lo[:, :nb] + hi[:, :nb])
    lb, sm = _tangent(mod, lo, hi)
    # branching: smear in (s, alpha); the widest t-side on boxes where (3.18)/(3.19) may bind
    w = hi - lo
    scaled = w / np.maximum(mod.hi0 - mod.lo0, 1e-300)
    sm = np.where(np.isnan(sm), 0.0, sm)
    finite = np.all(np.isfinite(sm), axis=1) & np.any(sm > 0, axis=1)
    sa_scaled = scaled[:, :nb]
    sdim = np.where(finite, np.argmax(np.where(np.isfinite(sm), sm, 0.0), axis=1), np.argmax(sa_scaled, axis=1))
    sdim = np.where(w[np.arange(m), sdim] > 0, sdim, np.argmax(sa_scaled, axis=1))
    t_scaled = scaled[:, nb:]
    tdim = nb + np.argmax(t_scaled, axis=1)
    use_t = (pcls == 2) & (t_scaled.max(axis=1) > sa_scaled.max(axis=1))
    use_t |= sa_scaled.max(axis=1) <= 0
    sdim = np.where(use_t, tdim, sdim)
    return lb, cb, sdim


def _box_bounds(mod: MinDistanceModel, lo, hi):
    """The ``bound`` function of the search: propagate (3.15) and the order, discard boxes
    that violate (3.18)/(3.19) for sure, bound the rest."""
    live = mod.propagate(lo, hi)
    lo, hi = lo[live], hi[live]
    if lo.shape[0] == 0:
        return None
    pc = mod.pair_class(lo, hi)
    live = pc != 0
    lo, hi, pc = lo[live], hi[live], pc[live]
    if lo.shape[0] == 0:
        return None
    lb, cb, sdim = _bounds(mod, lo, hi, pc)
    r = np.arange(lo.shape[0])
    return Boxes(lo, hi, lb, np.where(hi[r, sdim] - lo[r, sdim] <= 0, -1, sdim), cb)  # -1: zero width


def _candidate(mod: MinDistanceModel, boxes: Boxes):
    """Incumbent candidate: the best box centre (s, alpha) with the largest feasible t."""
    n = mod.n
    cb, lo, hi = boxes.centre, boxes.lo, boxes.hi
    s = cb[:, :n]
    al = np.concatenate([np.zeros((cb.shape[0], 1)), cb[:, n:]], axis=1)
    t, ok = mod.best_t(s, lo[:, mod.ti], hi[:, mod.ti])
    if not np.any(ok):
        return None
    P = mod.positions(s[ok], al[ok], t[ok])
    f = mod.feasible_points(P)
    if not np.any(f):
        return None
    P = P[f]
    v = mod.values(P)
    j = int(np.argmin(v))
    return (P[j], float(v[j])) if math.isfinite(v[j]) else None


def _start(mod: MinDistanceModel, P):
    """A configuration and its objective value (inf when infeasible)."""
    return P, (float(mod.values(P[None])[0]) if mod.feasible_points(P[None])[0] else math.inf)


def solve_global_min_distance(inst: PlacementInstance, *, gap: float, time_limit: float, batch: int, warm_start: bool,
                              seed: int, max_boxes: int) -> Result:
    """Verified interval branch-and-bound for d_i >= d_min; Result with incumbent, bound and gap.

    Called by :func:`airsurv_opt.solve.placement_global.solve_global`, whose options (and
    their defaults) these are."""
    t0 = time.perf_counter()
    if gap <= 0:
        raise ParameterError("gap: must be > 0 for the interval branch-and-bound")
    mod = MinDistanceModel(inst)
    start = local_incumbent(inst, seed, lambda p: _start(mod, p)) if warm_start else None
    search = branch_and_bound(mod.lo0, mod.hi0, lambda lo, hi, _: _box_bounds(mod, lo, hi),
                              lambda boxes: _candidate(mod, boxes), gap=gap, time_limit=time_limit, batch=batch,
                              max_boxes=max_boxes, t0=t0, incumbent=start)
    stats = {"variables": mod.nv, "bounding_variables": mod.nb,
             "symmetry": {"rotation": True, "reflection": True, "order": mod.order},
             "boxes": search.boxes, "open_boxes": search.open_boxes}
    return certified_result(inst, search, search.x, stats=stats, seed=seed, elapsed=time.perf_counter() - t0,
                            infeasible=search.status == "optimal" and not search.unresolved,
                            message=None if search.stop_reason else "no feasible point found")
