"""Track-to-track fusion of the UAVs' tracks (§4.5, [24]).

Two fusers, both for tracks of the same target in the same state space:

* ``fuse_information`` — information-form sum P⁻¹ = Σ P_s⁻¹, x = P Σ P_s⁻¹ x_s: exact when
  the track errors are independent (e.g. tracks from disjoint measurement sets with
  negligible common process noise); optimistic otherwise.
* ``covariance_intersection`` — P⁻¹ = Σ w_s P_s⁻¹ with w on the simplex minimizing tr P
  (Julier & Uhlmann 1997): consistent for any unknown cross-correlation.  This is the
  default in ``fuse`` because the UAVs' tracks share the target's process noise.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import minimize, minimize_scalar

from airsurv_opt.errors import ParameterError


def _check(xs, Ps):
    xs = np.asarray(xs, dtype=float)
    Ps = np.asarray(Ps, dtype=float)
    if xs.ndim != 2 or Ps.shape != (xs.shape[0], xs.shape[1], xs.shape[1]):
        raise ParameterError("xs must be (S, n) and Ps (S, n, n)")
    return xs, Ps


def fuse_information(xs: np.ndarray, Ps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Information-sum fusion of S tracks (assumes independent errors)."""
    xs, Ps = _check(xs, Ps)
    Is = np.linalg.inv(Ps)
    P = np.linalg.inv(Is.sum(0))
    x = P @ np.einsum("sij,sj->i", Is, xs)
    return x, 0.5 * (P + P.T)


def _ci(xs, Is, w):
    Iw = np.einsum("s,sij->ij", w, Is)
    P = np.linalg.inv(Iw)
    return P @ np.einsum("s,sij,sj->i", w, Is, xs), 0.5 * (P + P.T)


def covariance_intersection(xs: np.ndarray, Ps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Covariance intersection of S tracks with trace-optimal weights."""
    xs, Ps = _check(xs, Ps)
    Is = np.linalg.inv(Ps)
    S = xs.shape[0]
    if S == 1:
        return xs[0].copy(), Ps[0].copy()
    if S == 2:
        res = minimize_scalar(lambda a: np.trace(_ci(xs, Is, np.array([a, 1 - a]))[1]), bounds=(0.0, 1.0),
                              method="bounded", options={"xatol": 1e-10})
        w = np.array([res.x, 1 - res.x])
    else:
        def f(v):
            e = np.exp(v - v.max())
            return np.trace(_ci(xs, Is, e / e.sum())[1])
        v = minimize(f, np.zeros(S), method="Nelder-Mead", options={"xatol": 1e-8, "fatol": 1e-10}).x
        w = np.exp(v - v.max())
        w /= w.sum()
    x, P = _ci(xs, Is, w)
    return x, P


def fuse(xs: np.ndarray, Ps: np.ndarray, method: str = "ci") -> tuple[np.ndarray, np.ndarray]:
    """Fuse the UAVs' tracks of one target: ``method`` "ci" (default) or "information"."""
    if method == "ci":
        return covariance_intersection(xs, Ps)
    if method == "information":
        return fuse_information(xs, Ps)
    raise ParameterError(f"method must be 'ci' or 'information', got {method!r}")
