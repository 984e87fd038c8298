"""Certified lower bound of one mode pattern of (4.30) by a spatial branch-and-bound on the path controls.

The search runs over boxes of the 2SH controls (κ_{s,h} = gT tan ϑ_{s,h}/V (4.2)–(4.3), a bijection of
the bank box (4.5), and ψ_{s,h} (4.6)).  The bound of a box B rests on three facts:

* **Cut (convexity).**  The predicted position trace φ_{q,h} of (4.16)–(4.19) is convex and
  Loewner-nonincreasing in the scaled information Ĩ_{q,1..h} (``solve.ecm_trace_cuts``), so for any
  point Î: Σ_h a_h u_h Σ_q φ_{q,h}(Ĩ) ≥ C + Σ_{q,h'} ⟨G_{q,h'}, Ĩ_{q,h'}⟩ with
  G_{q,h'} = Σ_{h≥h'} a_h u_h ∇_{Ĩ_{h'}} φ_{q,h}(Î) ⪯ 0 (the aggregated cut, (4.20)–(4.21)).
* **P_d upper bound.**  Ĩ_{q,h'} = Σ_s r(P_d) F(t_{q,h'} − p_{s,h'}) (4.18) with F ⪰ 0 the position FIM
  (3.5b)/(3.11b) and r(P_d) nondecreasing; as ⟨G⁻, F⟩ ≤ 0 for the negative part G⁻ of G, the linear part is
  ≥ Σ_s r_hi(B) ⟨G⁻, F(t − p_{s,h'}(κ, ψ))⟩ with r_hi(B) the IRF of a rigorous upper bound of P_d over the
  waypoints of B (``solve.ecm_reach.pd_node`` on the box's own reachable set, its ``lipschitz`` forms: a base
  M_c/N_c below 0.02 decided like any other, the clipped (4.34) across ρ1 / ρ2 where (4.35) cannot switch, an
  undecided FOV bounded by the in-FOV node; the positive part of G, if rounding leaves one, is dropped:
  r ⟨G⁺, F⟩ ≥ 0).  Where every branch is decided (``_smooth_node``) P_d is kept as a Lipschitz function of
  the waypoint instead.
* **Mean-value form.**  That sum separates over the UAVs; each UAV's part ℓ_s is a smooth function of its 2H
  controls, bounded below over B by its value at Baumann's centre plus the interval gradient (forward-mode
  outward-rounded interval arithmetic of ``solve.placement_interval``, exact kinematics (4.2)–(4.4) with
  sin κ/κ, (1 − cos κ)/κ as series plus their truncation bound) times the box; coordinates in which the
  gradient has one sign are fixed at the minimising end and the gradient is re-enclosed on that face.
  The penalties (4.23)–(4.29) are ≥ their natural interval extension over the waypoint boxes (≥ 0).

Per box two cuts are tried, the incumbent's and the one at the box's centre, and the larger bound is kept.
The bound of a box converges to the objective as the box shrinks (the cut is tight at its point, the
mean-value form is second order), except across P_d / FOV discontinuities, where it converges to the
better side's value (the infimum).  Validity holds up to floating point in the centre values (relative
~1e-13) and the evaluator's own consistency with the cut oracle (``tests/test_ecm_global.py`` checks the
bound against the evaluator at sampled points and against brute force on a small step).

``solve_pattern`` is a best-first search with a node (box) limit and an optional time limit; with the node
limit alone the result does not depend on the machine.  ``optimal`` only when every box is closed within
the gap of the incumbent.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import detection, irf, kinematics, measurement, pcrlb
from airsurv_opt.estimation.motion import pos_index
from airsurv_opt.estimation.predictive import anti_jamming_available
from airsurv_opt.evaluation.ecm import Decision, StepProblem, evaluate, mode_patterns, penalties
from airsurv_opt.result import Status, StepResult
from airsurv_opt.solve.ecm_reach import SIGMA_POINTS, Reach, pd_node
from airsurv_opt.solve.ecm_trace_cuts import UNIQ, _sI, traces_and_grad
from airsurv_opt.solve.placement_interval import G, I

VT = kinematics.SPEED * kinematics.DT
_SERIES_TOL = 1e-15  # bound on the truncation of the sin κ/κ, (1 − cos κ)/κ series and their derivatives (|κ| ≤ 0.04)


# ----------------------------------------------------------------------------- controls

def kappa_max(prob: StepProblem) -> float:
    """κ_max = gT tan Θ / V (4.2)–(4.5)."""
    return float(kinematics.kappa(prob.max_bank))


def to_controls(prob: StepProblem, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Points Z (N, S, 2H) = [κ_0..κ_{H−1}, ψ_0..ψ_{H−1}] per UAV → bank, fpa (N, S, H)."""
    H = prob.H
    bank = np.arctan(Z[..., :H] * kinematics.SPEED / (kinematics.G * kinematics.DT))
    return np.clip(bank, -prob.max_bank, prob.max_bank), np.clip(Z[..., H:], -prob.max_fpa, prob.max_fpa)


def from_controls(prob: StepProblem, bank: np.ndarray, fpa: np.ndarray) -> np.ndarray:
    """bank, fpa (S, H) → the point (S, 2H) of the search space."""
    k = np.clip(kinematics.kappa(np.clip(bank, -prob.max_bank, prob.max_bank)), -kappa_max(prob), kappa_max(prob))
    return np.concatenate([k, np.clip(fpa, -prob.max_fpa, prob.max_fpa)], -1)


# ----------------------------------------------------------------------------- interval kinematics

def _const(c: np.ndarray, like: G) -> G:
    """A constant (array) as an interval-gradient value of the shape and variables of ``like``."""
    z = np.zeros_like(like.v.lo)
    c = np.broadcast_to(np.asarray(c, float), z.shape)
    return G(I(c + z), [I(z) for _ in like.d])


def _widen(g: G, eps: float) -> G:
    """g with its value and every derivative widened by ±eps (a truncation bound)."""
    return G(I(g.v.lo - eps, g.v.hi + eps), [I(d.lo - eps, d.hi + eps) for d in g.d])


def waypoint_enclosure(prob: StepProblem, lo: np.ndarray, hi: np.ndarray) -> tuple[list, list]:
    """Waypoints after steps 1..H of every UAV over boxes [lo, hi] (M, S, 2H) as interval-gradient triples
    (x, y, z) with arrays (M, S) and derivatives w.r.t. the UAV's own 2H controls, and the headings after
    each step: (4.2)–(4.4) with sin κ/κ, (1 − cos κ)/κ as series plus their truncation bound."""
    H = prob.H
    nv = 2 * H
    kap = [G.var(lo[:, :, h], hi[:, :, h], h, nv) for h in range(H)]
    psi = [G.var(lo[:, :, H + h], hi[:, :, H + h], H + h, nv) for h in range(H)]
    like = kap[0]
    x, y, z = (_const(prob.pos0[:, i], like) for i in range(3))
    chi = None
    pts, chis = [], []
    for h in range(H):
        k = kap[h]
        k2 = k.sqr()
        k4 = k2.sqr()
        s1 = _widen(1.0 - k2 * (1 / 6) + k4 * (1 / 120) - k4 * k2 * (1 / 5040), _SERIES_TOL)
        c1 = _widen(k * (0.5 - k2 * (1 / 24) + k4 * (1 / 720) - k4 * k2 * (1 / 40320)), _SERIES_TOL)
        if chi is None:
            cc = I(np.broadcast_to(np.cos(prob.heading0), like.v.lo.shape))
            sc = I(np.broadcast_to(np.sin(prob.heading0), like.v.lo.shape))
            cc, sc = I(cc.lo - 1e-16, cc.hi + 1e-16), I(sc.lo - 1e-16, sc.hi + 1e-16)
        else:
            cc, sc = chi.cos(), chi.sin()
        vtc = psi[h].cos() * VT
        x = x + vtc * (s1 * cc - c1 * sc)  # (4.4)
        y = y + vtc * (s1 * sc + c1 * cc)  # (4.4)
        z = z + psi[h].sin() * VT  # (4.4)
        chi = k + _const(prob.heading0, like) if chi is None else k + chi  # (4.2)
        pts.append((x, y, z))
        chis.append(chi)
    return pts, chis


# ----------------------------------------------------------------------------- the linear part of a cut

def _fim_coeffs() -> tuple[float, float]:
    """σ_r²/σ_θ², σ_r²/σ_φ² (m²) of the scaled FIM Ĩ = σ_r² I (3.5b)/(3.11b)."""
    var_r, var_t, var_p = np.diagonal(measurement.noise_cov("radar"))
    return float(var_r / var_t), float(var_r / var_p)


class _Fl:
    """Float arrays with the method names of the interval types (the centre values share ``_term``)."""

    __slots__ = ("x",)

    def __init__(self, x):
        self.x = np.asarray(x, float)

    @staticmethod
    def _w(o):
        return o.x if isinstance(o, _Fl) else o

    def __add__(self, o):
        return _Fl(self.x + self._w(o))

    __radd__ = __add__

    def __sub__(self, o):
        return _Fl(self.x - self._w(o))

    def __rsub__(self, o):
        return _Fl(self._w(o) - self.x)

    def __mul__(self, o):
        return _Fl(self.x * self._w(o))

    __rmul__ = __mul__

    def sqr(self):
        return _Fl(self.x * self.x)

    def recip(self):
        return _Fl(1.0 / self.x)


def _term(dx, dy, dz, Gm, ka: float, kb: float):
    """⟨G, Ĩ⟩ of one unit-weight radar measurement at d = (dx, dy, dz) = target − UAV:
    ka uᵀGu/ρ⁴ + kb vᵀGv/(ρ² d⁴) + dᵀGd/d² with u = (−dy, dx, 0), v = (−dx dz, −dy dz, ρ²) (3.5b)/(3.11b);
    ``Gm`` the entries (00, 01, 02, 11, 12, 22).  For floats (``_Fl``) and interval types alike."""
    g00, g01, g02, g11, g12, g22 = Gm
    dx2, dy2, dxy, dz2 = dx.sqr(), dy.sqr(), dx * dy, dz.sqr()
    rho2 = dx2 + dy2
    uGu = dy2 * g00 + dxy * (g01 * -2.0) + dx2 * g11
    hq = dx2 * g00 + dxy * (g01 * 2.0) + dy2 * g11
    lin = dx * g02 + dy * g12
    vGv = hq * dz2 + rho2 * dz * lin * (-2.0) + rho2.sqr() * g22
    dGd = hq + dz2 * g22 + dz * lin * 2.0
    ir, idd = rho2.recip(), (rho2 + dz2).recip()
    return uGu * ir.sqr() * ka + vGv * ir * idd.sqr() * kb + dGd * idd


@dataclass
class Cut:
    """Aggregated cuts, one per box: f ≥ C + Σ_{q,h'} ⟨G_{q,h'}, Ĩ_{q,h'}⟩ (module doc); ``C`` (M,), ``Gn``
    (M, Q, H, 6) the entries (00, 01, 02, 11, 12, 22) of the negative parts G⁻."""

    C: np.ndarray
    Gn: np.ndarray

    def take(self, idx: np.ndarray) -> Cut:
        return Cut(self.C[idx], self.Gn[idx])


def _aggregate(prob: StepProblem, modes: np.ndarray, Ih: np.ndarray, phi: np.ndarray, g: np.ndarray) -> tuple:
    """C and the entries of G⁻_{q,h'} of the cut at Î (Q, H, 6) with traces φ (Q, H), gradients g (Q, H, 6H)."""
    H = prob.H
    w = np.asarray(prob.decay, float) * np.asarray(modes, float)  # a_h u_h (4.20)-(4.21)
    Gs = np.einsum("h,qhk->qk", w, g).reshape(-1, H, 6)  # Σ_h a_h u_h ∇_{Ĩ_h'} φ_h
    C = float(np.sum(w[None] * phi) - np.sum(Gs * Ih))
    M = np.empty(Gs.shape[:2] + (3, 3))
    M[..., 0, 0], M[..., 1, 1], M[..., 2, 2] = Gs[..., 0], Gs[..., 3], Gs[..., 5]
    M[..., 0, 1] = M[..., 1, 0] = 0.5 * Gs[..., 1]
    M[..., 0, 2] = M[..., 2, 0] = 0.5 * Gs[..., 2]
    M[..., 1, 2] = M[..., 2, 1] = 0.5 * Gs[..., 4]
    lam, V = np.linalg.eigh(M)
    M = M - np.einsum("...ik,...k,...jk->...ij", V, np.maximum(lam, 0.0), V)  # G⁻ = G − G⁺ (dropping G⁺: valid)
    shift = np.maximum(np.linalg.eigvalsh(M).max(-1), 0.0) * (1 + 1e-9)
    M = M - (shift + 1e-15 * np.abs(M).max((-1, -2)))[..., None, None] * np.eye(3)  # G⁻ ⪯ 0 despite rounding
    return C, np.stack([M[..., 0, 0], M[..., 0, 1], M[..., 0, 2], M[..., 1, 1], M[..., 1, 2], M[..., 2, 2]], -1)


def _infos(prob: StepProblem, bank: np.ndarray, fpa: np.ndarray, modes: np.ndarray) -> np.ndarray:
    """``ecm_trace_cuts.info_at`` for a batch of plans (M, S, H) → Ĩ (M, Q, H, 6)."""
    M = bank.shape[0]
    _, parts = evaluate(prob, bank, fpa, np.broadcast_to(modes, (M, prob.H)), return_parts=True)
    n = prob.target_pred.shape[-1]
    R = measurement.noise_cov("radar")
    r = irf.irf(parts["pd"], irf.whitened_density(prob.clutter_density, R), 3)  # (M, S, Q, H)
    r = r * np.asarray(modes, bool)[None, None, None, :]
    Im = pcrlb.position_information("radar", prob.target_pred[..., pos_index(n)][None, None],
                                    parts["pos"][:, :, None], R, weight=r).sum(1)  # (M, Q, H, 3, 3)
    return _sI() * np.stack([Im[..., i, j] for i, j in UNIQ], -1)


def cut_at(prob: StepProblem, modes: np.ndarray, bank: np.ndarray, fpa: np.ndarray) -> Cut:
    """The aggregated cuts at plans bank, fpa (M, S, H) (one per plan)."""
    Ih = _infos(prob, bank, fpa, modes)
    Cs, Gs = [], []
    for Im in Ih:
        phi, g = traces_and_grad(prob, Im)
        C, ent = _aggregate(prob, modes, Im, phi, g)
        Cs.append(C)
        Gs.append(ent)
    return Cut(np.array(Cs), np.array(Gs))


# ----------------------------------------------------------------------------- P_d over a box

def _box_reach(prob: StepProblem, wp: list, chis: list, n: int, s: int) -> Reach:
    """The reachable set (``ecm_reach.Reach``) of UAV s enclosing its interval waypoints in box n."""
    S, H = prob.S, prob.H
    cxy = np.zeros((S, H, 2))
    R, dchi = np.zeros(H), np.zeros(H)
    zlo, zhi, chi_mid = np.zeros((S, H)), np.zeros((S, H)), np.zeros((S, H))
    for h in range(H):
        x, y, z = (c.v for c in wp[h])
        cxy[s, h] = 0.5 * (x.lo[n, s] + x.hi[n, s]), 0.5 * (y.lo[n, s] + y.hi[n, s])
        R[h] = math.hypot(0.5 * (x.hi[n, s] - x.lo[n, s]), 0.5 * (y.hi[n, s] - y.lo[n, s])) * (1 + 1e-12) + 1e-9
        zlo[s, h], zhi[s, h] = z.lo[n, s] - 1e-9, z.hi[n, s] + 1e-9
        c = chis[h].v
        chi_mid[s, h] = 0.5 * (c.lo[n, s] + c.hi[n, s])
        dchi[h] = 0.5 * (c.hi[n, s] - c.lo[n, s]) + 1e-12
    return Reach(cxy, R, zlo, zhi, chi_mid, dchi, kappa_max(prob))


def _pd_hi(node: dict) -> float:
    """A rigorous upper bound of P_d at a ``pd_node``."""
    if node["kind"] == "zero":
        return 0.0
    if node["kind"] == "const":
        return float(node["value"])
    return float(node["hi"])


@dataclass
class Pattern:
    """The fixed data of one mode pattern: modes, anti-jamming availability, jammer-estimate errors."""

    prob: StepProblem
    modes: np.ndarray
    aj: np.ndarray
    err: np.ndarray
    lam: float  # whitened clutter density of the IRF
    kmax: float

    @staticmethod
    def of(prob: StepProblem, modes: np.ndarray) -> Pattern:
        R = getattr(prob, "R", None)
        if (R is not None and not np.array_equal(np.asarray(R, float), measurement.noise_cov("radar"))) or \
                getattr(prob, "snr_pfa", None) is not None:
            raise ParameterError("ecm_bnb: the bound is built for the default radar Σ (4.14) and an FIM without "
                                 "the P_d-dependent noise scale (StepProblem.R must be that Σ, snr_pfa None)")
        modes = np.asarray(modes, bool)
        aj = anti_jamming_available(modes[None], prob.L, prob.passive_now)[0]
        lam = float(irf.whitened_density(prob.clutter_density, measurement.noise_cov("radar")))
        return Pattern(prob, modes, aj, prob.angle_error_for(modes[0]), lam, kappa_max(prob))

    def root(self) -> tuple[np.ndarray, np.ndarray]:
        """The whole box (1, S, 2H) of (4.5)–(4.6)."""
        p = self.prob
        hi = np.broadcast_to(np.concatenate([np.full(p.H, self.kmax), np.full(p.H, p.max_fpa)]), (p.S, 2 * p.H))
        return -hi[None].copy(), hi[None].copy()


def pd_upper(pat: Pattern, wp: list, chis: list, known: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Upper bounds of P_d (M, S, Q, H) over the boxes whose interval waypoints are ``wp``, whether each is
    final (zero / const: sub-boxes inherit it) and the ``pd_node`` of each computed one (else None).  ``known`` (M, S, Q, H): NaN where to compute, else an
    upper bound to keep (inherited from the parent box: valid in its sub-boxes)."""
    prob = pat.prob
    out = np.array(known, float, copy=True)
    final = np.zeros(out.shape, bool)
    nodes = np.full(out.shape, None, dtype=object)
    for n, s, q, h in zip(*np.nonzero(np.isnan(out))):
        if not pat.modes[h]:
            out[n, s, q, h], final[n, s, q, h] = 0.0, True
            continue
        nd = pd_node(prob, _box_reach(prob, wp, chis, n, s), s, q, h, bool(pat.aj[h]), pat.err[s, :, h],
                     lipschitz=True)
        out[n, s, q, h] = _pd_hi(nd)
        final[n, s, q, h] = nd["kind"] in ("zero", "const")
        nodes[n, s, q, h] = nd
    return out, final, nodes


# ----------------------------------------------------------------------------- P_d as a function of the waypoint

def _gwhere(mask: np.ndarray, a: G, b: G) -> G:
    """Elementwise choice between two interval-gradient values."""
    return G(I(np.where(mask, a.v.lo, b.v.lo), np.where(mask, a.v.hi, b.v.hi)),
             [I(np.where(mask, x.lo, y.lo), np.where(mask, x.hi, y.hi)) for x, y in zip(a.d, b.d)])


def _ghull(a: G, b: G, vlo: np.ndarray, vhi: np.ndarray) -> G:
    """Value [vlo, vhi] with the union of the derivative enclosures of a and b (generalized gradient of a
    Lipschitz min / max / |·| where both pieces are possible)."""
    return G(I(vlo, vhi), [I(np.minimum(x.lo, y.lo), np.maximum(x.hi, y.hi)) for x, y in zip(a.d, b.d)])


def _gmin(a: G, b: G) -> G:
    """min(a, b), elementwise (Lipschitz: derivative hull where the order is undecided)."""
    amb = ~((a.v.hi <= b.v.lo) | (b.v.hi <= a.v.lo))
    out = _gwhere(a.v.hi <= b.v.lo, a, b)
    hull = _ghull(a, b, np.minimum(a.v.lo, b.v.lo), np.minimum(a.v.hi, b.v.hi))
    return _gwhere(amb, hull, out)


def _gabs(a: G) -> G:
    """|a| (derivative hull of ±a where a's interval contains 0)."""
    neg = -a
    out = _gwhere(a.v.lo >= 0, a, neg)
    amb = (a.v.lo < 0) & (a.v.hi > 0)
    hull = _ghull(a, neg, np.zeros_like(a.v.lo), np.maximum(-a.v.lo, a.v.hi))
    return _gwhere(amb, hull, out)


def _gasin(a: G) -> G:
    """asin of a ∈ [0, 1) (outward-rounded), derivative 1/√(1 − a²)."""
    lo, hi = np.clip(a.v.lo, -1.0, 1.0), np.clip(a.v.hi, -1.0, 1.0)
    v = I(np.nextafter(np.arcsin(lo), -np.inf) - 1e-16, np.nextafter(np.arcsin(hi), np.inf) + 1e-16)
    der = (1.0 - a.v.sqr()).sqrt().recip()
    return G(v, [x * der for x in a.d])


def _gconst(c, like: G) -> G:
    return _const(c, like)


_SMOOTH_TH_MIN = 1e-4  # rad: below, √|a × w|² has no useful derivative bound (the term is not smooth-modelled)


def _smooth_node(nd: dict) -> bool:
    """A ``pd_node`` whose P_d is a Lipschitz function of the waypoint on the box: the sigma-point law with
    every part const or a decided (4.34)/(4.35) formula with the M_c/N_c base (``detection.pd_model``; any base,
    also below 0.02; the clipped form across ρ1 / ρ2, ``ecm_reach._clip_ok``), the FOV surely in, the LOS angles
    clear of 0 and below π/2."""
    if nd["kind"] != "expected" or nd["fov_amb"]:
        return False
    th = nd["th"]
    if th.size and (th[:, 0].min() < _SMOOTH_TH_MIN or th[:, 1].max() > 1.5):
        return False
    for _, _, p in nd["parts"]:
        if p["kind"] == "const":
            continue
        if p["kind"] != "formula" or p.get("base") is None or p.get("cap") != "base" or p["case"] not in ("f2", "min"):
            return False
    return True


def _pd_of_d(pat: Pattern, dG: list, nodes: list, ts, tq, th_, smooth: np.ndarray) -> G:
    """P_d (4.34)–(4.35), sigma-point form, as an interval-gradient function of d = t − p (M, T) for the
    smooth nodes (elsewhere a meaningless value, masked by the caller)."""
    prob = pat.prob
    Jn = prob.jammer_pred.shape[0]
    M, T = smooth.shape
    n = prob.target_pred.shape[-1]
    tpos = prob.target_pred[..., pos_index(n)]
    r1, r2 = np.rad2deg(detection.RHO1), np.rad2deg(detection.RHO2)
    like = dG[0]
    a2 = dG[0].sqr() + dG[1].sqr() + dG[2].sqr()
    thetas = []
    for j in range(Jn):
        wv = prob.jammer_pred[j, th_] - tpos[tq, th_]  # (T, 3) jammer − target
        w_ = [I(np.broadcast_to(wv[None, :, c], (M, T))) for c in range(3)]
        b = [dG[c] + _gconst(wv[None, :, c], like) for c in range(3)]  # jammer − UAV
        cr = [dG[1] * w_[2] - dG[2] * w_[1], dG[2] * w_[0] - dG[0] * w_[2], dG[0] * w_[1] - dG[1] * w_[0]]  # a × b = a × w
        num = (cr[0].sqr() + cr[1].sqr() + cr[2].sqr()).sqrt()
        den = (a2 * (b[0].sqr() + b[1].sqr() + b[2].sqr())).sqrt()
        x = num / den
        x = G(I(np.maximum(x.v.lo, 0.0), np.minimum(x.v.hi, 1.0)), x.d)
        thetas.append(_gasin(x))  # θ(x_q, s, x_j) ∈ [0, π/2)
    # per element: the spreads e_j and the parts of the node
    e = np.zeros((M, T, Jn))
    pd = _gconst(0.0, like)
    names = [nm for nm, _ in SIGMA_POINTS]
    for name, wgt in SIGMA_POINTS:
        is_const = np.zeros((M, T), bool)
        cval, base, cc = np.zeros((M, T)), np.zeros((M, T)), np.zeros((M, T))
        case_min = np.zeros((M, T), bool)
        clip = np.zeros((M, T), bool)
        J1 = np.zeros((M, T, Jn), bool)
        for m_, t_ in zip(*np.nonzero(smooth)):
            nd = nodes[m_][t_]
            e[m_, t_] = nd["e"]
            part = nd["parts"][names.index(name)][2]
            if part["kind"] == "const":
                is_const[m_, t_], cval[m_, t_] = True, part["value"]
            else:
                base[m_, t_] = part["base"]
                J1[m_, t_, part["J1"]] = True
                case_min[m_, t_] = part["case"] == "min"
                clip[m_, t_] = bool(part.get("clip", False))
                cc[m_, t_] = part.get("c", 0.0)
        acc = _gconst(10.0, like)  # min over J1 of the sigma-point angles
        for j in range(Jn):
            tj = thetas[j]
            ej = _gconst(e[..., j], like)
            if name == "plus":
                sp = tj + ej
            elif name == "abs":
                sp = _gabs(tj - ej)
            else:
                sp = (tj.sqr() + _gconst(e[..., j] ** 2, like)).sqrt()
            acc = _gwhere(J1[..., j], _gmin(acc, sp), acc)
        has_j1 = J1.any(-1)
        frac = (r1 - acc * (180 / np.pi)) * (1 / (r1 - r2))
        if clip.any():  # the candidates' form (ecm_reach._clip_ok): clip(frac, 0, 1), Lipschitz across ρ1 and ρ2
            fc = _gmin(_gpos(frac), _gconst(1.0, like))
            frac = _gwhere(clip, fc, frac)
        f2 = _gwhere(has_j1, frac * I(-(base - detection.PD_JAMMED)) + _gconst(base, like), _gconst(base, like))  # (4.34)
        f2c = f2 + _gconst(cc, like)
        capped = _ghull(f2c, _gconst(0.0, like), np.minimum(f2c.v.lo, base), np.minimum(f2c.v.hi, base))
        f3 = _gwhere(f2c.v.hi <= base, f2c, _gwhere(f2c.v.lo >= base, _gconst(base, like), capped))  # (4.35)
        part_pd = _gwhere(case_min, f3, f2)
        part_pd = _gwhere(is_const, _gconst(cval, like), part_pd)
        pd = pd + part_pd * wgt
    return pd


def _irf_g(pat: Pattern, pd: G) -> G:
    """r(P_d) of (4.18): piecewise linear and nondecreasing in P_d (``estimation.irf``), so r ∈ [r(lo), r(hi)]
    and its derivative is P_d's times the slopes of the segments met."""
    g = irf.PD_GRID
    v = irf.irf(g, np.full(g.shape, pat.lam), 3)
    sl = np.diff(v) / np.diff(g)
    lo, hi = np.clip(pd.v.lo, 0.0, 1.0), np.clip(pd.v.hi, 0.0, 1.0)
    ilo = np.clip(np.searchsorted(g, lo, side="right") - 1, 0, len(sl) - 1)
    ihi = np.clip(np.searchsorted(g, hi, side="left") - 1, 0, len(sl) - 1)
    ihi = np.maximum(ihi, ilo)
    smin = np.full(lo.shape, np.inf)
    smax = np.full(lo.shape, -np.inf)
    for k in range(len(sl)):  # slopes of the segments [ilo, ihi]
        inside = (k >= ilo) & (k <= ihi)
        smin = np.where(inside, np.minimum(smin, sl[k]), smin)
        smax = np.where(inside, np.maximum(smax, sl[k]), smax)
    rl = irf.irf(lo, np.full(lo.shape, pat.lam), 3)
    rh = irf.irf(hi, np.full(hi.shape, pat.lam), 3)
    val = I(rl - 1e-12 * np.abs(rl) - 1e-15, rh + 1e-12 * np.abs(rh) + 1e-15)
    s_i = I(smin * (1 - 1e-12) - 1e-12, smax * (1 + 1e-12) + 1e-12)
    return G(val, [x * s_i for x in pd.d])


# ----------------------------------------------------------------------------- the bound of a batch of boxes

def _terms(pat: Pattern):
    """The (s, q, h) of the active steps, as index arrays."""
    prob = pat.prob
    Q = prob.target_pred.shape[0]
    idx = [(s, q, h) for s in range(prob.S) for q in range(Q) for h in range(prob.H) if pat.modes[h]]
    return tuple(np.array(a, int) for a in zip(*idx)) if idx else (np.zeros(0, int),) * 3


def _linear_part(pat: Pattern, lo, hi, wp, r_hi, nodes, cut: Cut) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ℓ_s = Σ_{q,h} ρ ⟨G⁻_{q,h}, F(t_{q,h} − p_{s,h})⟩ over the boxes, ρ = r(P_d(p)) on the smooth nodes
    (``_smooth_node``) and r_hi elsewhere: natural-extension lower bound (M, S), the interval gradient w.r.t.
    the UAV's controls, lo/hi (M, S, 2H) (chain rule through ``wp``), and the smooth mask (M, T)."""
    prob = pat.prob
    M, S, nv = lo.shape
    ts, tq, th = _terms(pat)
    n = prob.target_pred.shape[-1]
    tpos = prob.target_pred[..., pos_index(n)]
    ka, kb = _fim_coeffs()
    dG = []
    for c in range(3):  # d = t − p as the variables of a 3-gradient, per (box, term)
        p = [wp[h][c].v for h in range(prob.H)]
        plo = np.stack([p[h].lo[:, s] for s, h in zip(ts, th)], 1)
        phi = np.stack([p[h].hi[:, s] for s, h in zip(ts, th)], 1)
        t = tpos[tq, th, c][None]
        dG.append(G.var(t - phi - 1e-9, t - plo + 1e-9, c, 3))
    Gm = [I(cut.Gn[:, tq, th, e]) for e in range(6)]
    nd_t = nodes[:, ts, tq, th]
    smooth = np.vectorize(lambda x: x is not None and _smooth_node(x), otypes=[bool])(nd_t) if nd_t.size else \
        np.zeros(nd_t.shape, bool)
    rG = _gconst(r_hi[:, ts, tq, th], dG[0])
    if smooth.any():
        rG = _gwhere(smooth, _irf_g(pat, _pd_of_d(pat, dG, nd_t, ts, tq, th, smooth)), rG)
    val = _term(dG[0], dG[1], dG[2], Gm, ka, kb) * rG
    nat = np.zeros((M, S))
    glo, ghi = np.zeros((M, S, nv)), np.zeros((M, S, nv))
    for s in range(S):
        sel = ts == s
        if not sel.any():
            continue
        nat[:, s] = val.v.lo[:, sel].sum(1)
        for k in range(nv):
            acc = None
            for c in range(3):  # ∂ℓ/∂u_k = −Σ_c ∂ψ/∂d_c ∂p_c/∂u_k
                J = I(np.stack([wp[h][c].d[k].lo[:, s] for h in th[sel]], 1),
                      np.stack([wp[h][c].d[k].hi[:, s] for h in th[sel]], 1))
                part = I(val.d[c].lo[:, sel], val.d[c].hi[:, sel]) * J
                acc = part if acc is None else acc + part
            glo[:, s, k], ghi[:, s, k] = -acc.hi.sum(1), -acc.lo.sum(1)
    return nat, glo, ghi, smooth


def _centre_values(pat: Pattern, Zc: np.ndarray, r_hi: np.ndarray, smooth: np.ndarray, cut: Cut) -> np.ndarray:
    """ℓ_s (M, S) at points Zc (M, S, 2H), in floats (ρ = r of the evaluator's P_d on the smooth nodes)."""
    prob = pat.prob
    bank, fpa = to_controls(prob, Zc)
    ts, tq, th = _terms(pat)
    M = Zc.shape[0]
    _, parts = evaluate(prob, bank, fpa, np.broadcast_to(pat.modes, (M, prob.H)), return_parts=True)
    pos = parts["pos"]
    n = prob.target_pred.shape[-1]
    d = prob.target_pred[..., pos_index(n)][tq, th][None] - pos[:, ts, th]  # (M, T, 3)
    ka, kb = _fim_coeffs()
    t = _term(_Fl(d[..., 0]), _Fl(d[..., 1]), _Fl(d[..., 2]), [cut.Gn[:, tq, th, e] for e in range(6)], ka, kb).x
    rho = r_hi[:, ts, tq, th]
    if smooth.any():
        r_true = irf.irf(parts["pd"][:, ts, tq, th], np.full(smooth.shape, pat.lam), 3)
        rho = np.where(smooth, r_true, rho)
    t = t * rho
    out = np.zeros(Zc.shape[:2])
    for s in range(prob.S):
        out[:, s] = t[:, ts == s].sum(1)
    return out


def _gpos(g: G) -> G:
    """max(g, 0) (Lipschitz: derivative hull of g' and 0 where the sign is undecided)."""
    zero = _gconst(0.0, g)
    out = _gwhere(g.v.lo >= 0, g, zero)
    amb = (g.v.lo < 0) & (g.v.hi > 0)
    return _gwhere(amb, _ghull(g, zero, np.zeros_like(g.v.lo), g.v.hi), out)


def _penalty_part(pat: Pattern, wp: list) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A_kᵀ P_k (4.23)–(4.29) over the boxes: natural-extension lower bound (M,) and interval gradient lo/hi
    (M, S, 2H) w.r.t. the controls (each max(·, 0) as a Lipschitz function; distances through 3-gradients
    of the difference vectors, chained with the waypoints' derivatives)."""
    prob = pat.prob
    w, al, lim = prob.w, prob.alpha, prob.limits
    S, H = prob.S, prob.H
    n = prob.target_pred.shape[-1]
    tpos = prob.target_pred[..., pos_index(n)]
    M, nv = wp[0][0].v.lo.shape[0], len(wp[0][0].d)
    nat = np.zeros(M)
    glo, ghi = np.zeros((M, S, nv)), np.zeros((M, S, nv))

    def add(term: G, weight: float, chain: list) -> None:
        """Accumulate weight · max(term, 0); ``chain`` [(s, sign, point)]: the term's 3 variables are
        sign × the coordinates of ``point`` (UAV s's waypoint, with derivatives w.r.t. its controls)."""
        nonlocal nat
        t = _gpos(term) * weight
        nat = nat + t.v.lo
        for s, sign, pt in chain:
            for k in range(nv):
                acc = None
                for c in range(len(t.d)):
                    part = t.d[c] * pt[c].d[k] * sign
                    acc = part if acc is None else acc + part
                glo[:, s, k] += acc.lo
                ghi[:, s, k] += acc.hi

    def dist(e_lo, e_hi):  # ‖e‖ as a 3-gradient in e
        eG = [G.var(e_lo[i], e_hi[i], i, 3) for i in range(3)]
        return (eG[0].sqr() + eG[1].sqr() + eG[2].sqr()).sqrt()

    def point(h, s):
        return [G(I(wp[h][c].v.lo[:, s], wp[h][c].v.hi[:, s]), [I(d.lo[:, s], d.hi[:, s]) for d in wp[h][c].d])
                for c in range(3)]

    for h in range(H):
        dec = float(prob.decay[h])
        if dec == 0:
            continue
        for s in range(S):
            pt = point(h, s)
            zG = G.var(pt[2].v.lo, pt[2].v.hi, 0, 1)
            if np.any(pt[2].v.hi > al[0] * lim["h_max"]):
                add(zG - al[0] * lim["h_max"], dec * w[0], [(s, 1.0, pt[2:])])  # (4.23)
            if np.any(pt[2].v.lo < al[1] * lim["h_min"]):
                add(al[1] * lim["h_min"] - zG, dec * w[0], [(s, -1.0, pt[2:])])
            for pts, wi, ai, dlim in ((tpos[:, h], w[1], al[2], lim["d_target"]),
                                      (prob.jammer_pred[:, h], w[2], al[3], lim["d_jammer"])):
                for c0 in pts:  # (4.24), (4.25): α d − ‖p − c‖, e = p − c
                    e_lo = [pt[i].v.lo - c0[i] for i in range(3)]
                    e_hi = [pt[i].v.hi - c0[i] for i in range(3)]
                    lo_d = np.sqrt(sum(np.where(e_lo[i] > 0, e_lo[i], np.where(e_hi[i] < 0, -e_hi[i], 0.0)) ** 2
                                       for i in range(3)))
                    if np.any(lo_d * (1 - 1e-9) < ai * dlim):
                        add(ai * dlim - dist(e_lo, e_hi), dec * wi, [(s, 1.0, pt)])
            for s2 in range(s + 1, S):  # (4.26), (4.27), ordered pairs: twice; e = p_s − p_s2
                pt2 = point(h, s2)
                e_lo = [pt[i].v.lo - pt2[i].v.hi for i in range(3)]
                e_hi = [pt[i].v.hi - pt2[i].v.lo for i in range(3)]
                Dss = dist(e_lo, e_hi)
                add(al[4] * lim["d_uav_min"] - Dss, dec * 2 * w[3], [(s, 1.0, pt), (s2, -1.0, pt2)])
                add(Dss - al[5] * lim["d_uav_max"], dec * 2 * w[4], [(s, 1.0, pt), (s2, -1.0, pt2)])
    return nat, glo, ghi


def _centre_penalty(pat: Pattern, Zc: np.ndarray) -> np.ndarray:
    """A_kᵀ P_k at points Zc (M, S, 2H), by the evaluator's ``penalties``."""
    prob = pat.prob
    bank, fpa = to_controls(prob, Zc)
    pos, _ = kinematics.propagate(prob.pos0, prob.heading0, bank, fpa, max_bank=None, max_fpa=None)
    return penalties(prob, pos) @ np.asarray(prob.decay, float)


def _mean_value(pat: Pattern, lo, hi, wp, r_hi, nodes, cut: Cut, refine: bool = True
                ) -> tuple[np.ndarray, np.ndarray]:
    """Lower bounds (M,) of ℓ + A_kᵀP_k over the boxes (ℓ = Σ_s ℓ_s the cut's linear part) — the mean-value form
    at Baumann's centre and the natural extension; with ``refine`` also on the face where the monotone
    coordinates sit at their minimising end (valid: the function is monotone in them over the box) — and the
    branching score (M, S, 2H): gradient width × box."""
    nat, glo, ghi, smooth = _linear_part(pat, lo, hi, wp, r_hi, nodes, cut)
    pnat, pglo, pghi = _penalty_part(pat, wp)
    glo, ghi = glo + pglo, ghi + pghi
    nat = nat.sum(1) + pnat
    with np.errstate(invalid="ignore", divide="ignore"):
        c = np.where(glo >= 0, lo, np.where(ghi <= 0, hi, (ghi * lo - glo * hi) / (ghi - glo)))  # Baumann
    c = np.where(np.isfinite(c), np.clip(c, lo, hi), 0.5 * (lo + hi))
    v = _centre_values(pat, c, r_hi, smooth, cut).sum(1) + _centre_penalty(pat, c)
    da, db = lo - c, hi - c
    with np.errstate(invalid="ignore"):
        t = np.minimum(np.minimum(glo * da, glo * db), np.minimum(ghi * da, ghi * db))
    mv = v + np.sum(np.where(np.isnan(t), 0.0, t), (-1, -2))
    lb = np.maximum(np.where(np.isfinite(mv), mv - 1e-12 * (np.abs(v) + np.abs(mv)), -np.inf), nat)
    with np.errstate(invalid="ignore"):
        score = np.where(np.isfinite(ghi - glo), (ghi - glo) * (hi - lo), 1e300 * (hi - lo))
    if refine:
        mono = (glo > 0) | (ghi < 0)
        rows = np.flatnonzero(mono.any((1, 2)))
        if rows.size:
            lo2, hi2 = lo[rows].copy(), hi[rows].copy()
            lo2 = np.where(ghi[rows] < 0, hi[rows], lo2)
            hi2 = np.where(glo[rows] > 0, lo[rows], hi2)
            wp2, _ = waypoint_enclosure(pat.prob, lo2, hi2)
            lb2, _ = _mean_value(pat, lo2, hi2, wp2, r_hi[rows], nodes[rows], cut.take(rows), refine=False)
            lb[rows] = np.maximum(lb[rows], lb2)
    return lb, score


def bound_boxes(pat: Pattern, lo: np.ndarray, hi: np.ndarray, cuts: list[Cut], known: np.ndarray | None = None
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Lower bounds (M,) of the pattern's objective over boxes [lo, hi] (M, S, 2H): the best of the ``cuts``
    (each a ``Cut`` with one row per box, or one row for all), penalties included.  ``known``: inherited
    P_d upper bounds (``pd_upper``).  Returns (bound, branching score (M, S, 2H), P_d upper bounds, finality)."""
    prob = pat.prob
    M = lo.shape[0]
    wp, chis = waypoint_enclosure(prob, lo, hi)
    Q = prob.target_pred.shape[0]
    pdh, final, nodes = pd_upper(pat, wp, chis, np.full((M, prob.S, Q, prob.H), np.nan) if known is None else known)
    r_hi = np.where(pdh > 0, irf.irf(pdh, np.full(pdh.shape, pat.lam), 3) * (1 + 1e-12), 0.0)  # IRF nondecreasing
    best = np.full(M, -np.inf)
    score = np.zeros(lo.shape)
    for c in cuts:
        if c.C.shape[0] != M:
            c = Cut(np.broadcast_to(c.C, (M,)), np.broadcast_to(c.Gn, (M,) + c.Gn.shape[1:]))
        v, sc = _mean_value(pat, lo, hi, wp, r_hi, nodes, c)
        lb = c.C + v - 1e-12 * np.abs(c.C)
        better = lb > best
        best = np.where(better, lb, best)
        score = np.where(better[:, None, None], sc, score)
    return best, score, pdh, final


# ----------------------------------------------------------------------------- the search

def solve_pattern(prob: StepProblem, modes: np.ndarray, incumbent: tuple[np.ndarray, np.ndarray] | None = None,
                  upper: float | None = None, gap: float = 1e-6, node_limit: int = 20000,
                  time_limit: float | None = None, batch: int = 128) -> StepResult:
    """Best-first branch-and-bound of one mode pattern (module doc).

    ``incumbent`` (bank, fpa) (S, H): the start plan (its cut is used in every box); ``upper``: a known
    objective value to prune against (e.g. the exact RHC's); boxes whose bound is within ``gap`` (relative)
    of the best known value are closed; ``node_limit``: boxes bounded at most; ``time_limit``: s (None:
    none — then the result does not depend on the machine).  Returns a StepResult: ``bound`` the smallest bound
    of the boxes closed or left open, a valid lower bound of the pattern's minimum (with ``upper``: of
    min(minimum, upper)); ``objective`` the best plan found (the evaluator's value); ``status`` optimal only
    when every box was closed within the gap and the plan's value is within it of the bound."""
    t0 = time.perf_counter()
    modes = np.asarray(modes, bool)
    pat = Pattern.of(prob, modes)
    H = prob.H
    if incumbent is None:
        incumbent = (np.zeros((prob.S, H)), np.zeros((prob.S, H)))
    bank0, fpa0 = (np.clip(np.asarray(a, float), -m, m) for a, m in zip(incumbent, (prob.max_bank, prob.max_fpa)))
    best = {"value": float(evaluate(prob, bank0[None], fpa0[None], modes[None])[0]), "plan": (bank0, fpa0)}
    inc_cut = cut_at(prob, modes, bank0[None], fpa0[None])
    ub = [best["value"] if upper is None else min(best["value"], float(upper))]

    def bound(lo, hi, known):
        b, f = to_controls(prob, 0.5 * (lo + hi))
        vals = evaluate(prob, b, f, np.broadcast_to(modes, (len(b), H)))
        i = int(np.argmin(vals))
        if vals[i] < best["value"]:
            best.update(value=float(vals[i]), plan=(b[i], f[i]))
            ub[0] = min(ub[0], best["value"])
        return bound_boxes(pat, lo, hi, [inc_cut, cut_at(prob, modes, b, f)], known)

    heap, nid, n_boxes, closed_min = [], 0, 0, math.inf

    def push_all(lo, hi, known):
        nonlocal nid, n_boxes, closed_min
        lb, score, pdh, final = bound(lo, hi, known)
        n_boxes += lo.shape[0]
        kn = np.where(final, pdh, np.nan)  # sub-boxes inherit the final P_d bounds, redo the others
        for i in range(lo.shape[0]):
            if lb[i] >= ub[0] - gap * abs(ub[0]):
                closed_min = min(closed_min, float(lb[i]))
            else:
                heapq.heappush(heap, (float(lb[i]), nid, lo[i], hi[i], score[i], kn[i]))
                nid += 1

    lo0, hi0 = pat.root()
    push_all(lo0, hi0, None)
    limited = False
    while heap:
        if n_boxes >= node_limit or (time_limit is not None and time.perf_counter() - t0 > time_limit):
            limited = True
            break
        take = []
        while heap and len(take) < batch:
            it = heapq.heappop(heap)
            if it[0] >= ub[0] - gap * abs(ub[0]):
                closed_min = min(closed_min, it[0])
            else:
                take.append(it)
        if not take:
            break
        los, his, kns = [], [], []
        for _, _, lo, hi, sc, kn in take:  # bisect along the coordinate of the largest mean-value slack
            j = np.unravel_index(int(np.argmax(sc + 1e-12 * (hi - lo) / (hi0[0] - lo0[0]))), sc.shape)
            mid = 0.5 * (lo[j] + hi[j])
            a_hi, b_lo = hi.copy(), lo.copy()
            a_hi[j], b_lo[j] = mid, mid
            los += [lo, b_lo]
            his += [a_hi, hi]
            kns += [kn, kn]
        push_all(np.array(los), np.array(his), np.array(kns))
    open_min = min((it[0] for it in heap), default=math.inf)
    bnd = float(min(closed_min, open_min, ub[0]))
    proved = not limited and best["value"] - bnd <= gap * abs(best["value"]) * 1.001
    return StepResult(status=Status.OPTIMAL if proved else Status.TIME_LIMIT,
                      decision=Decision(bank=best["plan"][0], fpa=best["plan"][1], mode=modes),
                      objective=best["value"], bound=bnd, time_s=time.perf_counter() - t0, sense="min",
                      nodes=n_boxes, message="node or time limit" if limited else "",
                      stats={"open_boxes": len(heap), "limited": limited})


def solve_step(prob: StepProblem, hints: dict | None = None, primal: float | None = None, gap: float = 5e-6,
               node_limit: int = 20000, time_limit: float | None = None) -> StepResult:
    """Both mode patterns of (4.30) (``mode_patterns``): the step's valid lower bound is the smaller of the two
    patterns' bounds.  ``hints`` {pattern index: (bank, fpa)} start plans; ``primal`` a known objective value
    (e.g. the exact RHC's): the patterns without a hint are searched first, pruned against it (a pattern that
    cannot beat it is closed as soon as every box is above it), with at most half of ``time_limit``; the
    time left goes to the hinted pattern.  ``node_limit`` boxes per pattern.  ``stats["patterns"]``: the
    pattern StepResults in the order of ``mode_patterns``."""
    t0 = time.perf_counter()
    pats = mode_patterns(prob.H)
    hints = hints or {}
    order = sorted(range(len(pats)), key=lambda i: i in hints)  # hinted pattern(s) last
    res: list = [None] * len(pats)
    for n_done, i in enumerate(order):
        tl = None
        if time_limit is not None:
            left = time_limit - (time.perf_counter() - t0)
            tl = max(left / (len(pats) - n_done), 0.0)
        res[i] = solve_pattern(prob, pats[i], incumbent=hints.get(i), upper=primal if i not in hints else None,
                               gap=gap, node_limit=node_limit, time_limit=tl)
    j = int(np.argmin([r.objective for r in res]))
    bound = float(min(r.bound for r in res))
    proved = res[j].objective - bound <= gap * abs(res[j].objective) * 1.001 and not any(r.stats["limited"] for r in res)
    return StepResult(status=Status.OPTIMAL if proved else Status.TIME_LIMIT, decision=res[j].decision,
                      objective=res[j].objective, bound=bound, time_s=time.perf_counter() - t0, sense="min",
                      nodes=sum(r.nodes for r in res), stats={"patterns": res})
