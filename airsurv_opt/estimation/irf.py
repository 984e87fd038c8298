"""Information reduction factor r_k of (4.18) for a single target in clutter.

Model (Niu, Willett & Bar-Shalom 2001, "Matrix CRLB scaling due to measurements of
uncertain origin"; used by Tharmarasa et al. [34]): in the validation gate of probability
P_G (an n_z-ball of radius g in whitened measurement space e = Σ^{-1/2}(z − h(x))), the
target is detected with probability P_d, false alarms are Poisson with spatial density λ'
per unit *whitened* volume (λ' = λ |Σ|^{1/2}, λ per unit measurement volume) and uniform.
The likelihood of the gated set {e_i} is ∝ (1 − P_d P_G) λ' + P_d Σ_i φ(e_i), φ the standard
normal density, whose score is Σ^{-1/2}-scaled w = P_d Σ φ(e_i) e_i / [(1 − P_d P_G) λ' + P_d Σ φ(e_i)].
By isotropy E[w wᵀ] = r I, hence J_Z = r Hᵀ Σ⁻¹ H (4.18) with

    r(P_d, λ') = E|w|² / n_z,

an expectation over the number m of false alarms and their positions, i.e. a sum of
m·n_z-dimensional integrals.  These are computed **once** (per n_z) by randomized
quasi-Monte Carlo integration (scrambled Sobol points, fixed seed; the clutter-free
integrand |e_t|² serves as control variate, its mean is known exactly) on a (P_d, λ') grid and
interpolated bilinearly in (P_d, log10 λ').  With no clutter (λ' = 0) the integral is
r = P_d exactly (no gate is needed then) — that row is analytic.

Grid and gate are chosen here: P_d ∈ {0, 0.05, …, 1}, λ' ∈ {0} ∪ 10^[−8, −1] (29 log-spaced
values), P_G = 0.9999.  Densities above the grid are clamped to its last value.
"""

from __future__ import annotations

from functools import cache

import numpy as np
from scipy.special import gammaln, ndtri
from scipy.stats import chi2, poisson, qmc

from airsurv_opt.errors import ParameterError

GATE_PROB = 0.9999
PD_GRID = np.linspace(0.0, 1.0, 21)
LAM_GRID = np.logspace(-8.0, -1.0, 29)  # whitened density λ' (per unit whitened volume)
N_QMC = 1024  # Sobol points per false-alarm count m (power of two)
SEED = 20240605


def ball_volume(n: int, radius: float) -> float:
    return float(np.exp(0.5 * n * np.log(np.pi) - gammaln(0.5 * n + 1)) * radius**n)


def _ball_points(u: np.ndarray, n: int, g: float, target: bool) -> np.ndarray:
    """Map uniforms (..., n+1) to points in the g-ball: uniform (clutter) or truncated N(0, I) (target)."""
    d = ndtri(np.clip(u[..., :n], 1e-12, 1 - 1e-12))
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    if target:
        r = np.sqrt(chi2.ppf(u[..., n] * chi2.cdf(g * g, n), n))
    else:
        r = g * u[..., n] ** (1.0 / n)
    return d * r[..., None]


@cache
def table(nz: int, gate_prob: float = GATE_PROB, n_qmc: int = N_QMC, seed: int = SEED) -> np.ndarray:
    """r on the grid: array (len(PD_GRID), 1 + len(LAM_GRID)); column 0 is λ' = 0."""
    if nz not in (1, 2, 3):
        raise ParameterError(f"nz must be 1, 2 or 3, got {nz}")
    g = float(np.sqrt(chi2.ppf(gate_prob, nz)))
    vg = ball_volume(nz, g)
    pd = PD_GRID[:, None]
    lam = LAM_GRID[None, :]
    c = (2 * np.pi) ** (-nz / 2)
    mu = LAM_GRID * vg
    m_max = int(poisson.ppf(1 - 1e-9, mu.max())) + 1
    ew = np.zeros((PD_GRID.size, LAM_GRID.size))
    e2_exact = nz * chi2.cdf(g * g, nz + 2) / chi2.cdf(g * g, nz)
    for m in range(m_max + 1):
        pm = poisson.pmf(m, mu)  # (L,)
        cols = pm > 1e-12
        if not cols.any():
            continue
        u = qmc.Sobol(d=(m + 1) * (nz + 1), scramble=True, seed=seed + m).random(n_qmc)
        et = _ball_points(u[:, : nz + 1], nz, g, target=True)
        phi_t = c * np.exp(-0.5 * (et**2).sum(1))
        if m:
            cl = _ball_points(u[:, nz + 1:].reshape(n_qmc, m, nz + 1), nz, g, target=False)  # (N, m, nz)
            phi_c = c * np.exp(-0.5 * (cl**2).sum(2))
            s = phi_c.sum(1)
            sv = (phi_c[..., None] * cl).sum(1)
        else:
            s = np.zeros(n_qmc)
            sv = np.zeros((n_qmc, nz))
        base = (1 - pd * gate_prob) * lam[:, cols]  # (P, L')
        # target detected in the gate
        num_d = ((phi_t[:, None] * et + sv) ** 2).sum(1)  # (N,)
        den_d = base[None] + pd[None] * (phi_t + s)[:, None, None]
        # control variate |e_t|² (the integrand's limit without clutter), whose mean over the
        # truncated normal is known exactly: n_z F_{χ²(n_z+2)}(g²) / F_{χ²(n_z)}(g²)
        e2 = (et**2).sum(1)
        e_det = (pd[None] ** 2 * num_d[:, None, None] / den_d**2 - e2[:, None, None]).mean(0) + e2_exact
        # missed (or outside the gate): false alarms only
        num_m = (sv**2).sum(1)
        den_m = base[None] + pd[None] * s[:, None, None]
        with np.errstate(divide="ignore", invalid="ignore"):
            e_miss = pd**2 * np.where(den_m > 0, num_m[:, None, None] / den_m**2, 0.0).mean(0)
        ew[:, cols] += pm[cols][None] * (pd * gate_prob * e_det + (1 - pd * gate_prob) * e_miss)
    r = np.empty((PD_GRID.size, 1 + LAM_GRID.size))
    r[:, 0] = PD_GRID  # λ' = 0: r = P_d exactly
    r[:, 1:] = ew / nz
    return r


def whitened_density(density: float | np.ndarray, R: np.ndarray) -> np.ndarray:
    """λ' = λ |Σ|^{1/2}: false alarms per unit whitened measurement volume."""
    R = np.asarray(R, dtype=float)
    return np.asarray(density, dtype=float) * np.sqrt(np.linalg.det(R))


def irf(pd: float | np.ndarray, lam_w: float | np.ndarray, nz: int = 3) -> np.ndarray:
    """Interpolated r(P_d, λ') (bilinear in P_d and log10 λ'; linear in λ' below the grid)."""
    tab = table(nz)
    pd = np.clip(np.asarray(pd, dtype=float), 0.0, 1.0)
    lam_w = np.asarray(lam_w, dtype=float)
    if np.any(lam_w < 0):
        raise ParameterError("lam_w: clutter density must be >= 0")
    fp = pd * (PD_GRID.size - 1)
    i = np.minimum(fp.astype(int), PD_GRID.size - 2)
    tp = fp - i
    lo, hi = np.log10(LAM_GRID[0]), np.log10(LAM_GRID[-1])
    step = (hi - lo) / (LAM_GRID.size - 1)
    ll = np.log10(np.maximum(lam_w, LAM_GRID[0]))
    fl = np.clip((ll - lo) / step, 0.0, LAM_GRID.size - 1)
    j = np.minimum(fl.astype(int), LAM_GRID.size - 2)
    tl = fl - j
    col = tab[:, 1:]

    def at(ii, jj):
        return col[ii, jj]

    r_log = ((1 - tp) * ((1 - tl) * at(i, j) + tl * at(i, j + 1))
             + tp * ((1 - tl) * at(i + 1, j) + tl * at(i + 1, j + 1)))
    r0 = (1 - tp) * tab[i, 0] + tp * tab[i + 1, 0]
    below = lam_w < LAM_GRID[0]
    w = np.where(below, lam_w / LAM_GRID[0], 1.0)
    return np.where(below, (1 - w) * r0 + w * r_log, r_log)
