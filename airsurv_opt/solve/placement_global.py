"""Certified global optimum of the fixed-distance placement problem by a verified
interval branch-and-bound on the reduced angular variables.  (A minimum distance
(3.17) instead of a fixed one: :mod:`airsurv_opt.solve.placement_global_min`, to which
:func:`solve_global` dispatches.)

Why not SCIP: in a Cartesian lifting (FIM entries as auxiliary variables,
tr(F^-1) = tr(adj F)/det F) the McCormick-type relaxations of the cubic det F are weak
and the dual bound stalls far below the optimum.  With the distances fixed the problem
has only 2N-1 degrees of freedom, few enough for interval branch-and-bound (measured
times in ``benchmarks/results/placement.md``).

Reduced variables (all SI): the altitudes z_i in their bands (3.15) and the sensors'
azimuths alpha_i around the target, with symmetry breaking:
  * rotation about the target's vertical axis: alpha_1 = 0 (the FIM is invariant);
  * reflection in the vertical plane through sensor 1: alpha_2 in [0, pi];
  * sensor order (only when all sensors share noise and bounds): z_1 <= ... <= z_N;
  * (3.16) equal altitudes: one shared z variable.
The pairwise constraints (3.18)/(3.19) become interval constraints on
||s_i - s_j||^2 = 2 d^2 - 2 (r_i r_j cos(alpha_i - alpha_j) + z_i z_j), r_i = sqrt(d^2 - z_i^2).
The altitude band is clipped to |z_i - z_p| <= d (1 - 1e-6): at the pole the azimuth
of (3.3) is undefined (the thesis's phi != ±90° condition after (3.7)).

Per sensor the FIM entries of (3.5)/(3.11) in these variables (A = 1/((d^2 - z^2) sigma^2),
B = z^2/(d^4 gamma^2), C = (d^2 - z^2)/(d^2 eta^2), k2 = 1/(d^4 gamma^2), k3 = 1/(d^2 eta^2)):
  xx = A sin^2 a + (B + C) cos^2 a,   yy = A cos^2 a + (B + C) sin^2 a,
  xy = (B + C - A) sin(2a)/2,         zz = k2 (d^2 - z^2) + k3 z^2,
  xz = (k3 - k2) z r cos a,           yz = (k3 - k2) z r sin a
(used for the incumbents).  Lower bound on a box: the tangent bound (T) of
:mod:`~airsurv_opt.solve.placement_tangent`, tr(F^-1) >= 2 tr(H) - sum_i max tr(H^2 F_i)
with H = F(midpoint)^-1 and its optimal multiple, bounded sensor by sensor in
(s_i = z_i/d, alpha_i) with w = 1/d^2; branching on the coordinate of largest smear
|dh_i/dx_k|·w_k of the per-sensor terms.  (Measured against the bound it replaced —
the best of the natural interval extension of tr(adj F)/det F, sum_k 1/F_kk and a
5-variable mean-value form with a monotonicity collapse — Example 10 at h_min = 0 m:
certified in 24 484 boxes instead of a 15 % gap after 7.9 million boxes.)  Boxes that
violate a constraint for sure are discarded; the incumbent is the best of the IPOPT
multistart and of the feasible box midpoints.  The search itself (gap test, reported
bound, limits) is :func:`airsurv_opt.solve.interval_bnb.branch_and_bound`.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.evaluation.placement import placement_result
from airsurv_opt.instances.placement import PlacementInstance
from airsurv_opt.solve.interval_bnb import Boxes, branch_and_bound, certified_result, local_incumbent
from airsurv_opt.solve.placement_interval import F as Fl
from airsurv_opt.solve.placement_interval import I
from airsurv_opt.solve.placement_tangent import SensorBox, centre_inverse, noise_constants, tangent_bound

if TYPE_CHECKING:
    from airsurv_opt.result import Result

POLE = 1.0 - 1e-7  # clip of s = z/d (the band is clipped to |z| <= d (1 - 1e-6), see above)


class _Reduced:
    """Map between reduced variables and positions; the objective in any arithmetic."""

    def __init__(self, inst: PlacementInstance, symmetry: bool = True):
        if inst.d_target is None:
            raise ParameterError(
                "global: the certified solver needs fixed sensor-to-target distances (--d-target); "
                "with only a minimum distance the problem has no finite box"
            )
        self.inst = inst
        n = self.n = inst.n_sensors
        d = self.d = float(inst.d_target)
        tz = inst.target[2]
        self.tz = tz
        zlim = d * (1 - 1e-6)
        lo = [max(h - tz, -zlim) for h in inst.h_min]
        hi = [min(h - tz, zlim) for h in inst.h_max]
        self.equal = inst.equal_altitude and n > 1
        if self.equal:
            zlo, zhi = [max(lo)], [min(hi)]
        else:
            zlo, zhi = lo, hi
        self.nz = len(zlo)
        self.na = n - 1
        alo = [0.0] + [-math.pi] * (n - 2) if n >= 2 else []
        ahi = [math.pi] * (n - 1) if n >= 2 else []
        if not symmetry and n >= 2:
            alo = [-math.pi] * (n - 1)
        self.lo0 = np.array(zlo + alo, float)
        self.hi0 = np.array(zhi + ahi, float)
        self.order = symmetry and inst.identical_sensors() and not self.equal and n > 1
        sigma, gamma, eta = inst.noise()
        self.sig2 = [s * s for s in sigma]
        self.k2 = [1.0 / (d**4 * g * g) for g in gamma]
        self.k3 = [0.0 if eta is None else 1.0 / (d * d * e * e) for e in (eta or [1.0] * n)]
        self.dmin2 = inst.d_ss_min**2
        self.dmax2 = None if inst.d_ss_max is None else inst.d_ss_max**2
        self.consts = [noise_constants(sigma[i], gamma[i], None if eta is None else eta[i]) for i in range(n)]
        self.fconsts = (np.array([1 / x**2 for x in sigma]), np.array([1 / x**2 for x in gamma]),
                        None if eta is None else np.array([1 / x**2 for x in eta]))

    @property
    def nv(self):
        return self.nz + self.na

    def split(self, xs):
        z = [xs[0]] * self.n if self.equal else xs[: self.n]
        a = xs[self.nz :]
        return z, a

    def fim_entries(self, xs, zero):
        """FIM entries (a, b, c, d, e, f) = (xx, yy, zz, xy, xz, yz) in any arithmetic."""
        z, al = self.split(xs)
        d2 = self.d * self.d
        acc = None
        for i in range(self.n):
            zi = z[i]
            rr = (zi.sqr() * -1.0) + d2  # d^2 - z^2 = r^2
            A = rr.recip() * (1.0 / self.sig2[i])
            BC = zi.sqr() * self.k2[i] + rr * self.k3[i]
            zz = rr * self.k2[i] + zi.sqr() * self.k3[i]
            if i == 0:  # alpha_1 = 0: sin = 0, cos = 1
                xx, yy, xy = BC, A, None
                r = rr.sqrt()
                xz = zi * r * (self.k3[i] - self.k2[i])
                yz = None
            else:
                a = al[i - 1]
                s, c = a.sin(), a.cos()
                s2, c2 = s.sqr(), c.sqr()
                xx = A * s2 + BC * c2
                yy = A * c2 + BC * s2
                xy = (BC - A) * ((a * 2.0).sin() * 0.5)
                r = rr.sqrt()
                zr = zi * r * (self.k3[i] - self.k2[i])
                xz = zr * c
                yz = zr * s
            terms = [xx, yy, zz, xy, xz, yz]
            if acc is None:
                acc = [t if t is not None else zero() for t in terms]
            else:
                acc = [u if t is None else u + t for u, t in zip(acc, terms)]
        return acc

    def objective(self, xs, zero):
        a, b, c, d, e, f = self.fim_entries(xs, zero)
        m1 = b * c - f.sqr()
        m2 = a * c - e.sqr()
        m3 = a * b - d.sqr()
        det = a * m1 - d * (d * c - e * f) + e * (d * f - b * e)
        return (m1 + m2 + m3) / det, (a, b, c), det  # (3.14) via tr(adj F)/det F

    def constraints(self, xs):
        """List of (value, lo, hi) interval/float constraint expressions."""
        z, al = self.split(xs)
        out = []
        d2 = self.d * self.d
        rs = [((zi.sqr() * -1.0) + d2).sqrt() for zi in z]
        angs = [None] + list(al)
        for i in range(self.n):
            for j in range(i + 1, self.n):
                if angs[i] is None:
                    cosd = angs[j].cos()
                else:
                    cosd = (angs[j] - angs[i]).cos()
                dot = rs[i] * rs[j] * cosd + z[i] * z[j]
                D = (dot * -2.0) + 2 * d2  # ||s_i - s_j||^2, (3.18) (3.19)
                out.append((D, self.dmin2, self.dmax2))
        return out

    def order_constraints(self, xs):
        """Symmetry-breaking z_1 <= ... <= z_N (identical sensors only)."""
        if not self.order:
            return []
        z, _ = self.split(xs)
        return [(z[i + 1] - z[i], 0.0, None) for i in range(self.n - 1)]

    def positions(self, x):
        x = np.asarray(x, float)
        z = [x[0]] * self.n if self.equal else list(x[: self.n])
        al = [0.0] + list(x[self.nz :])
        p = np.asarray(self.inst.target, float)
        out = []
        for zi, ai in zip(z, al):
            r = math.sqrt(max(self.d**2 - zi * zi, 0.0))
            out.append([p[0] + r * math.cos(ai), p[1] + r * math.sin(ai), p[2] + zi])
        return np.array(out)

    def reduce(self, positions):
        """Reduced coordinates of a configuration (rotated/reflected/reordered into the domain)."""
        s = np.asarray(positions, float) - np.asarray(self.inst.target, float)
        if self.order:
            s = s[np.argsort(s[:, 2], kind="stable")]
        az = np.arctan2(s[:, 1], s[:, 0])
        az = (az - az[0] + math.pi) % (2 * math.pi) - math.pi
        if self.n >= 2 and az[1] < 0:
            az = -az
        z = s[:, 2]
        zs = [float(np.mean(z))] if self.equal else list(z)
        return np.clip(np.array(zs + list(az[1:])), self.lo0, self.hi0)


def _classify(red: _Reduced, lo, hi):
    """Per box, for the distance constraints (3.18)/(3.19) and for the order constraints
    separately: 0 violated for sure, 1 satisfied for sure, 2 undetermined."""
    xs = [I(lo[:, k], hi[:, k]) for k in range(red.nv)]
    out = []
    for cons in (red.constraints(xs), red.order_constraints(xs)):
        surely = np.ones(lo.shape[0], bool)
        never = np.zeros(lo.shape[0], bool)
        for D, cmin, cmax in cons:
            if cmin is not None:
                surely &= D.lo >= cmin
                never |= D.hi < cmin
            if cmax is not None:
                surely &= D.hi <= cmax
                never |= D.lo > cmax
        out.append(np.where(never, 0, np.where(surely, 1, 2)))
    return out[0], out[1]


def _point_feasible(red: _Reduced, x):
    xs = [Fl(x[:, k]) for k in range(red.nv)]
    ok = np.ones(x.shape[0], bool)
    for D, cmin, cmax in red.constraints(xs):
        if cmin is not None:
            ok &= D.x >= cmin
        if cmax is not None:
            ok &= D.x <= cmax
    return ok


def _bounds(red: _Reduced, lo, hi):
    """Lower bounds of the boxes (the tangent bound) and the coordinate to bisect each along."""
    m = lo.shape[0]
    lb, sm = _tangent(red, lo, hi)
    # branching direction: largest smear |dh_i/dx_k| * w_k, the widest scaled side if unknown
    w = hi - lo
    sm = np.where(np.isnan(sm), 0.0, sm)
    scaled = w / np.maximum(red.hi0 - red.lo0, 1e-300)
    finite = np.all(np.isfinite(sm), axis=1) & np.any(sm > 0, axis=1)
    sdim = np.where(finite, np.argmax(np.where(np.isfinite(sm), sm, 0.0), axis=1), np.argmax(scaled, axis=1))
    sdim = np.where(w[np.arange(m), sdim] > 0, sdim, np.argmax(scaled, axis=1))
    return lb, sdim


def _sensor_boxes(red: _Reduced, lo, hi) -> list[SensorBox]:
    """Per-sensor parts of the boxes for the tangent bound: s = z/d, w = 1/d^2 (fixed)."""
    m = lo.shape[0]
    inv_d = I(np.array(red.d)).recip()
    w = inv_d.sqr()
    W = I(np.full(m, w.lo), np.full(m, w.hi))
    out = []
    for i in range(red.n):
        k = 0 if red.equal else i
        s = I(lo[:, k], hi[:, k]) * inv_d
        s = I(np.maximum(s.lo, -POLE), np.minimum(s.hi, POLE))
        if i == 0:
            a = None
        else:
            j = red.nz + i - 1
            a = I(lo[:, j], hi[:, j])
        out.append(SensorBox(s, a, W, *red.consts[i]))
    return out


def _tangent(red: _Reduced, lo, hi):
    """Tangent bound (T) of :mod:`~airsurv_opt.solve.placement_tangent` with H = F(midpoint)^-1, and
    the smear of every variable (objective units; an equal-altitude z collects every sensor's)."""
    m = lo.shape[0]
    sbs = _sensor_boxes(red, lo, hi)
    H = centre_inverse(sbs, red.fconsts)
    lb, ss, sa = tangent_bound(H, sbs)
    sm = np.zeros((m, red.nv))
    for i in range(red.n):
        sm[:, 0 if red.equal else i] += ss[i]
        if i > 0:
            sm[:, red.nz + i - 1] += sa[i]
    return lb, sm


def _box_bounds(red: _Reduced, lo, hi):
    """The ``bound`` function of the search: discard boxes that violate (3.18)/(3.19) or the
    symmetry-breaking order z_1 <= ... <= z_N for sure (the order never cuts off an
    incumbent: relabelling identical sensors keeps the objective), bound the others."""
    dcls, ocls = _classify(red, lo, hi)
    live = (dcls != 0) & (ocls != 0)
    lo, hi = lo[live], hi[live]
    if lo.shape[0] == 0:
        return None
    lb, sdim = _bounds(red, lo, hi)
    point = np.max((hi - lo) / np.maximum(red.hi0 - red.lo0, 1e-300), axis=1) <= 0  # bound = value
    return Boxes(lo, hi, lb, np.where(point, -1, sdim), 0.5 * (lo + hi))


def _midpoint_candidate(red: _Reduced, boxes: Boxes):
    """The best feasible box midpoint, with its objective value."""
    c = boxes.centre
    pf = _point_feasible(red, c)
    if not np.any(pf):
        return None
    cv = red.objective([Fl(c[pf, k]) for k in range(red.nv)], lambda: Fl(np.zeros(int(pf.sum()))))[0].x
    cv = np.where(np.isfinite(cv), cv, np.inf)
    j = int(np.argmin(cv))
    return c[pf][j].copy(), float(cv[j])


def _start(red: _Reduced, positions):
    """Reduced point and objective value of a configuration (inf when infeasible)."""
    x = red.reduce(positions)
    if not _point_feasible(red, x[None, :])[0]:
        return x, math.inf
    return x, float(red.objective([Fl(x[k : k + 1]) for k in range(red.nv)], lambda: Fl(np.zeros(1)))[0].x[0])


def solve_global(
    inst: PlacementInstance,
    *,
    gap: float = 1e-4,
    time_limit: float = 60.0,
    batch: int = 8192,
    warm_start: bool = True,
    seed: int = 0,
    max_boxes: int = 30_000_000,
) -> Result:
    """Verified interval branch-and-bound; returns a Result with incumbent, bound and gap.

    Instances with a minimum sensor-to-target distance (``d_target_min``, (3.17)) go to
    :func:`airsurv_opt.solve.placement_global_min.solve_global_min_distance`."""
    if inst.d_target is None:
        from airsurv_opt.solve.placement_global_min import solve_global_min_distance

        return solve_global_min_distance(inst, gap=gap, time_limit=time_limit, batch=batch, warm_start=warm_start,
                                         seed=seed, max_boxes=max_boxes)
    t0 = time.perf_counter()
    if gap <= 0:
        raise ParameterError("gap: must be > 0 for the interval branch-and-bound")
    red = _Reduced(inst)
    start = local_incumbent(inst, seed, lambda p: _start(red, p)) if warm_start else None
    if np.any(red.lo0 > red.hi0):
        return placement_result(inst, method="global", solver="interval-bb", positions=None, status="infeasible",
                                time_s=time.perf_counter() - t0, message="altitude band empty")
    search = branch_and_bound(red.lo0, red.hi0, lambda lo, hi, _: _box_bounds(red, lo, hi),
                              lambda boxes: _midpoint_candidate(red, boxes), gap=gap, time_limit=time_limit,
                              batch=batch, max_boxes=max_boxes, t0=t0, incumbent=start)
    stats = {"boxes": search.boxes, "open_boxes": search.open_boxes, "variables": red.nv,
             "symmetry": {"rotation": True, "reflection": True, "order": red.order, "equal_altitude": red.equal}}
    positions = None if search.x is None else red.positions(search.x)
    return certified_result(inst, search, positions, stats=stats, seed=seed, elapsed=time.perf_counter() - t0,
                            infeasible=search.status == "optimal", message="")
