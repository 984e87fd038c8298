"""The SCIP model of one mode pattern of the step problem (4.30), built in named parts.

``build_model`` assembles, in this order (geometry in km):

1. ``_add_controls``: κ_{s,h} = gT tan ϑ / V (bank = atan(κV/(gT)), a bijection on the box (4.5))
   and ψ_{s,h} (4.6), optionally fixed to a small box around given controls;
2. ``_add_kinematics``: **exact** (4.2)–(4.4): headings χ = χ_0 + Σκ (4.2); the step
   V T cos ψ [cos χ · sin κ/κ − sin χ · (1−cos κ)/κ, …] with SCIP's own ``cos``/``sin`` of χ and ψ and
   sin κ/κ, (1−cos κ)/κ as their Taylor polynomials to O(κ⁸) (``solve.taylor``; |κ| ≤ 0.038: truncation
   < 1e-16 per step); waypoint bounds from the reachable sets (``solve.ecm_reach``);
3. ``_add_information``: per active step and target, Σ_s r(P_d) · FIM (4.18), P_d by the node kind of
   ``ecm_reach.pd_node`` and the forms of ``ecm_scip_forms``;
4. ``_add_trace_epigraph``: epigraph variables t_{q,h} ≥ every gradient cut of φ_{q,h}
   (``ecm_trace_cuts``), (4.19)–(4.21) scaled by 1/σ;
5. the penalties (4.23)–(4.29) (``ecm_scip_forms.penalties``), the objective, and a partial start.

Every part underestimates the evaluator's objective pointwise in the controls (``solve.ecm_scip``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from airsurv_opt.errors import ParameterError
from airsurv_opt.estimation import irf, kinematics, measurement
from airsurv_opt.estimation.motion import pos_index
from airsurv_opt.estimation.predictive import anti_jamming_available
from airsurv_opt.evaluation.ecm import StepProblem
from airsurv_opt.solve.ecm_reach import Reach, pd_node, reach_sets
from airsurv_opt.solve.ecm_scip_forms import (
    KM,
    _diff,
    fim_entries,
    irf_knots,
    pd_expected,
    pd_formula,
    pd_mixed,
    penalties,
)
from airsurv_opt.solve.taylor import cosc_series, sinc_series

if TYPE_CHECKING:
    import pyscipopt


def _check_monotone(prob: StepProblem) -> None:
    """The P_d relaxations and ≤ forms need r(P_d) nondecreasing."""
    R = measurement.noise_cov("radar")
    lam = float(irf.whitened_density(prob.clutter_density, R))
    v = irf.irf(irf.PD_GRID, np.full(irf.PD_GRID.shape, lam), 3)
    if np.any(np.diff(v) < 0):
        raise ParameterError("IRF not nondecreasing in P_d: the P_d relaxations of ecm_scip would be invalid")


@dataclass
class Built:
    """A built model and the handles the driver reads back."""

    m: object  # pyscipopt.Model
    kap: list  # [s][h] κ variables
    psi: list  # [s][h] ψ variables
    tvars: dict  # (q, h) -> t var
    Ivars: dict  # (q, h) -> list of 6 vars (active steps)
    sigma: float
    n_relaxed: int
    nodes: dict = field(default_factory=dict)  # (s, q, h) -> pd_node


def _new_model(scip, time_limit: float | None, feastol: float | None, quiet: bool, node_limit: int | None):
    m = scip.Model("ecm_step")
    if quiet:
        m.hideOutput()
    if time_limit is not None:
        m.setParam("limits/time", float(time_limit))
    if node_limit is not None:
        m.setParam("limits/nodes", int(node_limit))
    m.setParam("limits/gap", 1e-7)
    if feastol is not None:
        m.setParam("numerics/feastol", feastol)
    return m


def _add_controls(m, prob: StepProblem, rs: Reach, fix, fix_tol: float) -> tuple[list, list]:
    """κ and ψ variables (4.5)–(4.6); ``fix`` = (bank, fpa): boxes of half-width ``fix_tol`` around them."""
    S, H = prob.S, prob.H
    kap = [[m.addVar(f"kap{s}_{h}", lb=-rs.kmax, ub=rs.kmax) for h in range(H)] for s in range(S)]
    psi = [[m.addVar(f"psi{s}_{h}", lb=-prob.max_fpa, ub=prob.max_fpa) for h in range(H)] for s in range(S)]
    if fix is not None:
        fb, ff = (np.clip(np.asarray(a, float), -mx, mx) for a, mx in zip(fix, (prob.max_bank, prob.max_fpa)))
        for s in range(S):
            for h in range(H):
                kv = float(kinematics.kappa(fb[s, h]))
                # a box, not a point: point intervals propagated through the nonlinear equalities make
                # SCIP's presolve declare infeasibility by rounding
                m.chgVarLb(kap[s][h], max(kv - fix_tol, -rs.kmax))
                m.chgVarUb(kap[s][h], min(kv + fix_tol, rs.kmax))
                m.chgVarLb(psi[s][h], max(float(ff[s, h]) - fix_tol, -prob.max_fpa))
                m.chgVarUb(psi[s][h], min(float(ff[s, h]) + fix_tol, prob.max_fpa))
    return kap, psi


def _add_kinematics(m, scip, prob: StepProblem, rs: Reach, kap, psi) -> tuple[list, list]:
    """Waypoint variables X[s][h] = (x, y, z) (km) of (4.2)–(4.4) and the headings CHI[s][h] after each step."""
    S, H = prob.S, prob.H
    VT = kinematics.SPEED * kinematics.DT / KM
    X = [[None] * H for _ in range(S)]
    CHI = [[None] * H for _ in range(S)]
    for s in range(S):
        x, y, z = (float(v) / KM for v in prob.pos0[s])
        chi = float(prob.heading0[s])
        for h in range(H):
            k = kap[s][h]
            cp = m.addVar(f"cpsi{s}_{h}", lb=np.cos(prob.max_fpa) - 1e-9, ub=1.0)
            m.addCons(cp == scip.cos(psi[s][h]))
            if h == 0:
                cc, sc = float(np.cos(chi)), float(np.sin(chi))
            else:
                cc = m.addVar(f"cchi{s}_{h}", lb=-1.0, ub=1.0)
                sc = m.addVar(f"schi{s}_{h}", lb=-1.0, ub=1.0)
                m.addCons(cc == scip.cos(chi))
                m.addCons(sc == scip.sin(chi))
            s1, c1 = sinc_series(k), cosc_series(k)
            lo_xy = (rs.cxy[s, h] - rs.R[h]) / KM - 1e-6
            hi_xy = (rs.cxy[s, h] + rs.R[h]) / KM + 1e-6
            xn = m.addVar(f"x{s}_{h}", lb=lo_xy[0], ub=hi_xy[0])
            yn = m.addVar(f"y{s}_{h}", lb=lo_xy[1], ub=hi_xy[1])
            zn = m.addVar(f"z{s}_{h}", lb=rs.zlo[s, h] / KM - 1e-6, ub=rs.zhi[s, h] / KM + 1e-6)
            m.addCons(xn == x + VT * cp * (cc * s1 - sc * c1))  # (4.4)
            m.addCons(yn == y + VT * cp * (sc * s1 + cc * c1))  # (4.4)
            m.addCons(zn == z + VT * scip.sin(psi[s][h]))  # (4.4)
            chi = chi + k  # (4.2): κ = gT tan ϑ / V is the variable itself
            x, y, z = xn, yn, zn
            X[s][h] = (xn, yn, zn)
            CHI[s][h] = chi  # heading after step h (the FOV's array face)
    return X, CHI


class _Geometry:
    """Target-relative geometry of (s, q, h), created on first use: Δ = target − UAV, ρ², d², D (km)."""

    def __init__(self, m, tpos, X):
        self.m, self.tpos, self.X, self.cache = m, tpos, X, {}

    def __call__(self, s: int, q: int, h: int):
        if (s, q, h) in self.cache:
            return self.cache[(s, q, h)]
        m = self.m
        dx, dy, dz = _diff(m, f"{s}{q}{h}", self.tpos[q, h], self.X[s][h])
        rho2 = m.addVar(f"rho2_{s}{q}{h}", lb=1e-9)
        d2 = m.addVar(f"d2_{s}{q}{h}", lb=1e-9)
        m.addCons(rho2 == dx * dx + dy * dy)
        m.addCons(d2 == rho2 + dz * dz)
        D = m.addVar(f"D_{s}{q}{h}", lb=0.0)
        m.addCons(D * D == d2)
        self.cache[(s, q, h)] = (dx, dy, dz, rho2, d2, D)
        return self.cache[(s, q, h)]


def _irf_term(m, scip, prob: StepProblem, node: dict, geometry: _Geometry, X, CHI, jpos, s: int, q: int, h: int):
    """r(P_d) of (4.18) for one node: a constant (zero / const / relaxed) or the variable of its form."""
    kind = node["kind"]
    if kind == "zero":
        return 0.0
    if kind == "const":
        return float(irf_knots(prob, node["value"], node["value"])[1][0])
    if kind == "relaxed":
        return float(irf_knots(prob, node["hi"], node["hi"])[1][0])
    if kind == "expected":
        return pd_expected(m, scip, prob, node, geometry(s, q, h), X[s][h], CHI[s][h], jpos[:, h], s, q, h)
    if kind == "mixed":
        return pd_mixed(m, scip, prob, node, geometry(s, q, h), X[s][h], CHI[s][h], jpos[:, h], s, q, h)
    return pd_formula(m, scip, prob, node, geometry(s, q, h), X[s][h], jpos[:, h], s, q, h)


def _add_information(m, scip, prob: StepProblem, rs: Reach, modes, X, CHI) -> tuple[dict, dict, int]:
    """The scaled information Ĩ_{q,h} = Σ_s r(P_d) FIM (4.18) of every target q at every active step h:
    ({(q, h): 6 variables}, {(s, q, h): pd_node}, number of relaxed nodes)."""
    S, H = prob.S, prob.H
    n = prob.target_pred.shape[-1]
    Q = prob.target_pred.shape[0]
    aj = anti_jamming_available(modes[None], prob.L, prob.passive_now)[0]
    err = prob.angle_error_for(modes[0])  # (S, J, H)
    var_r, var_t, var_p = np.diagonal(measurement.noise_cov("radar"))
    var_rk = var_r / KM**2
    ka, kb = var_rk / var_t, var_rk / var_p
    tpos = prob.target_pred[..., pos_index(n)] / KM
    jpos = prob.jammer_pred / KM
    geometry = _Geometry(m, tpos, X)
    n_relaxed, nodes, Ivars = 0, {}, {}
    for q in range(Q):
        for h in range(H):
            if not modes[h]:
                continue
            terms = [[] for _ in range(6)]
            for s in range(S):
                node = pd_node(prob, rs, s, q, h, bool(aj[h]), err[s, :, h])
                nodes[(s, q, h)] = node
                if node["kind"] == "zero":
                    continue
                n_relaxed += node["kind"] == "relaxed"
                r = _irf_term(m, scip, prob, node, geometry, X, CHI, jpos, s, q, h)
                if isinstance(r, float) and r == 0.0:
                    continue
                for e, fe in enumerate(fim_entries(m, geometry(s, q, h), f"{s}{q}{h}", ka, kb)):
                    terms[e].append(r * fe)
            Iv = []
            for e in range(6):
                v = m.addVar(f"I{e}_{q}{h}", lb=None, ub=None)
                m.addCons(v == scip.quicksum(terms[e]) if terms[e] else v == 0)
                Iv.append(v)
            Ivars[(q, h)] = Iv
    return Ivars, nodes, n_relaxed


def _add_trace_epigraph(m, prob: StepProblem, modes, cuts, Ivars: dict, sigma: float) -> tuple:
    """t_{q,h} ≥ every gradient cut (valid: convex φ) and the objective part Σ a_{k+h} t_{q,h} (4.20)–(4.21),
    scaled by 1/σ: (objective, {(q, h): t})."""
    obj, tvars = 0, {}
    for q in range(prob.target_pred.shape[0]):
        for h in range(prob.H):
            if not modes[h] or prob.decay[h] == 0:
                continue
            t = m.addVar(f"t_{q}{h}", lb=0.0, ub=None)
            tvars[(q, h)] = t
            for Ih, phi, g in cuts:
                expr = float(phi[q, h])
                for hh in range(h + 1):
                    if (q, hh) not in Ivars:
                        continue
                    for e in range(6):
                        ge = float(g[q, h, 6 * hh + e])
                        if ge != 0.0:
                            expr = expr + ge * (Ivars[(q, hh)][e] - float(Ih[q, hh, e]))
                m.addCons(sigma * t >= expr)
            obj = obj + float(prob.decay[h]) * t  # (4.20)-(4.21), scaled by 1/σ
    return obj, tvars


def _add_hint(m, prob: StepProblem, kap, psi, hint) -> None:
    """(bank, fpa) as SCIP's partial start."""
    sol = m.createPartialSol()
    hb, hf = hint
    for s in range(prob.S):
        for h in range(prob.H):
            m.setSolVal(sol, kap[s][h], float(kinematics.kappa(np.clip(hb[s, h], -prob.max_bank, prob.max_bank))))
            m.setSolVal(sol, psi[s][h], float(np.clip(hf[s, h], -prob.max_fpa, prob.max_fpa)))
    m.addSol(sol)


def build_model(prob: StepProblem, modes: np.ndarray, cuts: list, sigma: float,
                fix: tuple[np.ndarray, np.ndarray] | None = None, hint: tuple[np.ndarray, np.ndarray] | None = None,
                time_limit: float | None = 60.0, feastol: float | None = None, quiet: bool = True,
                fix_tol: float = 1e-9, node_limit: int | None = None) -> Built:
    """The SCIP model of one mode pattern (module doc).  ``cuts``: list of (Î (Q, H, 6), φ (Q, H),
    ∇φ (Q, H, 6H)); ``sigma`` objective scale; ``fix`` = (bank, fpa) fixes the controls; ``hint`` =
    (bank, fpa) is given to SCIP as a partial start; ``time_limit`` (s, None: none) and ``node_limit``
    (branch-and-bound nodes, None: none) are SCIP's limits."""
    import pyscipopt as scip

    _check_monotone(prob)
    if not cuts:
        raise ParameterError("build_model: at least one cut point is needed (t would be unbounded below)")
    n = prob.target_pred.shape[-1]
    modes = np.asarray(modes, bool)
    rs = reach_sets(prob)
    m = _new_model(scip, time_limit, feastol, quiet, node_limit)
    kap, psi = _add_controls(m, prob, rs, fix, fix_tol)
    X, CHI = _add_kinematics(m, scip, prob, rs, kap, psi)
    Ivars, nodes, n_relaxed = _add_information(m, scip, prob, rs, modes, X, CHI)
    obj, tvars = _add_trace_epigraph(m, prob, modes, cuts, Ivars, sigma)
    obj = obj + penalties(m, prob, rs, X, prob.target_pred[..., pos_index(n)] / KM, prob.jammer_pred / KM, sigma)
    m.setObjective(obj, "minimize")
    if hint is not None and fix is None:
        _add_hint(m, prob, kap, psi, hint)
    return Built(m, kap, psi, tvars, Ivars, sigma, n_relaxed, nodes)


def plan_of(b: Built, prob: StepProblem, sol: pyscipopt.scip.Solution) -> tuple[np.ndarray, np.ndarray]:
    """The controls (bank, fpa) (S, H) of a SCIP solution."""
    m = b.m
    kv = np.array([[m.getSolVal(sol, k) for k in row] for row in b.kap])
    bank = np.clip(np.arctan(kv * kinematics.SPEED / (kinematics.G * kinematics.DT)), -prob.max_bank, prob.max_bank)
    fpa = np.clip(np.array([[m.getSolVal(sol, p) for p in row] for row in b.psi]), -prob.max_fpa, prob.max_fpa)
    return bank, fpa
