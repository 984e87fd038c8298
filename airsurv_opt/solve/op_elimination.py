"""Bound-driven elimination of edges and customers (reduced-cost fixing at the root; Kobeaga et al. 2023).

With an incumbent of value z* and the root LP (bound U, reduced costs r of the maximisation), every
point of the LP region, hence every route, satisfies  value ≤ U + Σ_{j at lower bound} r_j (x_j − l_j)
+ Σ_{j at upper bound} r_j (x_j − u_j), each term ≤ 0.  Only a route of value ≥ z* + δ can improve on
the incumbent, δ the granularity of the objective (the gcd of the scores when they are integers, else
0: only strictly better routes).  So

* an edge or customer at its lower bound 0 with U + r_j < z* + δ is used by no improving route: dropped
  from the graph (a customer with every edge at it);
* a column at its upper bound 1 with U − r_j < z* + δ is 1 in every improving route: fixed to 1.

The restricted model is therefore exact only for routes better than the incumbent: the backend searches
it with the objective limit z* + δ and, if it finds nothing, the incumbent is optimal.  If U < z* + δ
already, the incumbent is proven optimal by the root alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from airsurv_opt.models.op_undirected import OPModel, describe_op_graph
from airsurv_opt.solve.op_root import RootLP
from airsurv_opt.solve.op_separation import GSEC

#: Safety margin on the comparisons, relative to max(1, |z*|): LP duals are only feasible to ~1e-7.
TOLERANCE = 1e-6


def granularity(scores: np.ndarray) -> float:
    """The gcd of the customers' scores when all are integers (values of routes differ by multiples of it),
    else 0."""
    if len(scores) == 0 or not np.all(np.isclose(scores, np.round(scores))):
        return 0.0
    return float(math.gcd(*(int(round(s)) for s in scores if round(s) != 0)) or 0)


@dataclass(frozen=True)
class Elimination:
    """What the root bound did with the incumbent."""

    model: OPModel  # the restricted model (the original one when nothing was eliminated)
    target: float  # z* + δ (with the margin taken off): an improving route has at least this value
    limit: float  # the objective limit of the search: z* + δ/2, or z* when δ = 0 (solvers compare with a
    #               tolerance of ~1e-6, so the limit must sit clear of the values routes can take)
    proven: bool  # U < z* + δ: the incumbent is optimal
    edges_dropped: int
    customers_dropped: int
    fixed_to_one: int

    @property
    def restricted(self) -> bool:
        return bool(self.edges_dropped or self.customers_dropped or self.fixed_to_one)


def eliminate(model: OPModel, root: RootLP, incumbent: float) -> Elimination:
    """Reduced-cost elimination of ``model`` given the root LP and the incumbent's value (module docstring)."""
    delta = granularity(model.objective[model.n_edges:])
    target = incumbent + delta - TOLERANCE * max(1.0, abs(incumbent))
    limit = incumbent + delta / 2
    if root.bound < target:
        return Elimination(model, target, limit, True, 0, 0, 0)
    if len(root.values) == 0:  # no LP solved: no reduced costs
        return Elimination(model, target, limit, False, 0, 0, 0)
    v, r = root.values, root.reduced_costs
    at_lower = (v <= model.lower + 1e-9) & (r < 0)
    at_upper = (v >= model.upper - 1e-9) & (r > 0)
    drop = at_lower & (root.bound + r < target)
    fix = at_upper & (root.bound - r < target) & (model.upper == 1)
    m = model.n_edges
    graph = model.graph.restricted(~drop[:m], ~drop[m:])
    reduced = describe_op_graph(graph)
    lower = np.where(fix[_column_map(model, reduced)], 1.0, reduced.lower)
    restricted = replace(reduced, lower=lower)
    return Elimination(restricted, target, limit, False, int(drop[:m].sum()), int(drop[m:].sum()), int(fix.sum()))


def _column_map(model: OPModel, reduced: OPModel) -> np.ndarray:
    """For each column of ``reduced`` the column of ``model`` it comes from."""
    edges = np.array([model.graph.edge_id(int(a), int(b)) for a, b in reduced.graph.edges], dtype=np.int64)
    ys = np.array([model.y_col[int(i)] for i in reduced.graph.customers], dtype=np.int64)
    return np.concatenate([edges, ys])


def carried_cuts(cuts: list[GSEC], model: OPModel) -> list[GSEC]:
    """The root's GSECs that still mean something in the restricted ``model`` (customers dropped from the
    subsets; a cut whose k was dropped is implied by y_k = 0 and left out)."""
    keep = set(int(i) for i in model.graph.customers)
    out = []
    for cut in cuts:
        subset = tuple(i for i in cut.subset if i in keep)
        if cut.k in keep and len(subset) >= 2:
            out.append(GSEC(subset, cut.k))
    return out
