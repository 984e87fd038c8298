"""CasADi NLP of the constrained placement problem: objective (3.14) under (3.15)–(3.19).

Decision variables are the Cartesian sensor positions x = [x_1, y_1, z_1, ..., z_N]
(metres).  With ``fix_rotation`` sensor 1 is put on the half-plane y = 0, x >= 0
(azimuth 0; the FIM is invariant to rotations about the target's vertical axis,
thesis §3.6.5), which removes the rotational degeneracy for the static problem; the
trajectory planner keeps all coordinates free.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from airsurv_opt.estimation.fim import fim_casadi, trace_inv_fim_casadi
from airsurv_opt.instances.placement import PlacementInstance


@dataclass
class PlacementNLP:
    solver: object  # casadi.Function (nlpsol)
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    n: int
    has_param: bool  # a parameter vector (previous positions, for the per-step move limit)

    def solve(self, x0: np.ndarray, p: np.ndarray | None = None) -> tuple[np.ndarray, float, dict[str, Any]]:
        args = dict(x0=np.asarray(x0, float).ravel(), lbx=self.lbx, ubx=self.ubx, lbg=self.lbg, ubg=self.ubg)
        if self.has_param:
            args["p"] = np.asarray(p, float).ravel()
        sol = self.solver(**args)
        stats = self.solver.stats()
        return np.asarray(sol["x"]).reshape(self.n, 3), float(sol["f"]), stats


def build_nlp(
    inst: PlacementInstance,
    *,
    fix_rotation: bool = True,
    step: float | None = None,
    d_target_max: float | None = None,
    ipopt_options: dict | None = None,
) -> PlacementNLP:
    """Build the NLP once; solve it from many starts with :meth:`PlacementNLP.solve`.

    ``step``: if given, each sensor may move at most ``step`` metres from the previous
    positions (one time step of the trajectory planner at speed V: step = V·dt); the
    parameter vector is then [previous positions (3N), target estimate (3)] and the
    FIM and (3.17) are taken about that estimate.
    """
    import casadi as ca

    n = inst.n_sensors
    X = ca.SX.sym("x", 3 * n)
    S = ca.reshape(X, 3, n).T  # N×3
    sigma, gamma, eta = inst.noise()
    P = None
    if step is not None:
        # parameters: previous positions (3N) and the (estimated) target (3)
        P = ca.SX.sym("p", 3 * n + 3)
        tgt = [P[3 * n], P[3 * n + 1], P[3 * n + 2]]
    else:
        tgt = [float(v) for v in inst.target]
    F = fim_casadi(S, sigma, gamma, eta, tgt)  # (3.5) / (3.11)
    f = trace_inv_fim_casadi(F)  # (3.14)
    pt = ca.vertcat(*tgt)
    g, lbg, ubg = [], [], []
    inf = np.inf
    for i in range(n):
        d2 = ca.sumsqr(S[i, :].T - pt)
        if inst.d_target is not None:
            g.append(d2)
            lbg.append(inst.d_target**2)
            ubg.append(inst.d_target**2)
        else:
            g.append(d2)  # (3.17)
            lbg.append(inst.d_target_min**2)
            ubg.append(inf if d_target_max is None else d_target_max**2)
    if inst.equal_altitude:
        for i in range(1, n):
            g.append(S[i, 2] - S[0, 2])  # (3.16)
            lbg.append(0.0)
            ubg.append(0.0)
    for i in range(n):
        for j in range(i + 1, n):
            dd = ca.sumsqr(S[i, :] - S[j, :])
            g.append(dd)  # (3.18), (3.19)
            lbg.append(inst.d_ss_min**2)
            ubg.append(inf if inst.d_ss_max is None else inst.d_ss_max**2)
    if step is not None:
        Sp = ca.reshape(P[: 3 * n], 3, n).T
        for i in range(n):
            g.append(ca.sumsqr(S[i, :] - Sp[i, :]))  # speed limit V·dt per step
            lbg.append(0.0)
            ubg.append(step**2)
    lbx = np.full(3 * n, -inf)
    ubx = np.full(3 * n, inf)
    for i in range(n):
        lbx[3 * i + 2] = inst.h_min[i]  # (3.15)
        ubx[3 * i + 2] = inst.h_max[i]
    if fix_rotation and step is None:
        p = np.asarray(inst.target, float)
        lbx[1] = ubx[1] = p[1]
        lbx[0] = p[0]
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-10, "ipopt.max_iter": 500, "ipopt.bound_relax_factor": 0.0}
    opts.update(ipopt_options or {})
    nlp = {"x": X, "f": f, "g": ca.vertcat(*g)}
    if P is not None:
        nlp["p"] = P
    solver = ca.nlpsol("placement", "ipopt", nlp, opts)
    return PlacementNLP(solver, lbx, ubx, np.array(lbg, float), np.array(ubg, float), n, P is not None)
