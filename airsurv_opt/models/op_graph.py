"""Reach-based preprocessing of an OP instance: the reduced graph of the exact models.

Every point i with sp(start,i) + sp(i,end) > Tmax is dropped, and every edge {i,j}
that lies on no start→…→end path within the budget (the shortest such path is
start⇝i–j⇝end or start⇝j–i⇝end, ⇝ a shortest path: ``inst.shortest``, which is the
distance itself where the triangle inequality holds). A pair of customers that no path
within the budget visits both (start⇝i⇝j⇝end, either order) is a conflict. The model over this
graph is described in :mod:`op_undirected`.
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from airsurv_opt.instances.orienteering import LENGTH_TOLERANCE, OPInstance


@dataclass(frozen=True)
class OPGraph:
    """Points and edges that survive reach-based preprocessing."""

    inst: OPInstance
    nodes: np.ndarray  # original indices of kept points (start/end included)
    customers: np.ndarray  # kept points other than start/end
    edges: np.ndarray  # (m, 2) original indices, i < j
    cost: np.ndarray  # (m,) edge lengths
    conflicts: np.ndarray  # (c, 2) customer pairs that cannot both be visited

    @property
    def base_score(self) -> float:
        """Score of the start and end points, collected by every path."""
        return float(self.inst.score_array[list({self.inst.start, self.inst.end})].sum())

    @property
    def trivial(self) -> bool:
        """No customer can be visited: the direct path [start, end] is optimal."""
        return len(self.customers) == 0

    @cached_property
    def edge_index(self) -> dict[tuple[int, int], int]:
        return {(int(a), int(b)): k for k, (a, b) in enumerate(self.edges)}

    def edge_id(self, a: int, b: int) -> int | None:
        return self.edge_index.get((a, b) if a < b else (b, a))

    @cached_property
    def incidence(self) -> dict[int, np.ndarray]:
        """Edge ids incident to each kept point."""
        out = {int(v): [] for v in self.nodes}
        for k, (a, b) in enumerate(self.edges):
            out[int(a)].append(k)
            out[int(b)].append(k)
        return {v: np.asarray(ks, dtype=np.int64) for v, ks in out.items()}

    def inner_edges(self, subset: Collection[int]) -> np.ndarray:
        """Edge ids with both ends in ``subset``."""
        mask = np.zeros(self.inst.n, dtype=bool)
        mask[list(subset)] = True
        return np.nonzero(mask[self.edges[:, 0]] & mask[self.edges[:, 1]])[0]

    def boundary_edges(self, subset: Collection[int]) -> np.ndarray:
        """Edge ids with exactly one end in ``subset`` (δ(S))."""
        mask = np.zeros(self.inst.n, dtype=bool)
        mask[list(subset)] = True
        return np.nonzero(mask[self.edges[:, 0]] != mask[self.edges[:, 1]])[0]

    def route_from_edges(self, chosen: dict[int, int]) -> list[int] | None:
        """Walk the chosen edges (id → multiplicity) from start to end; None if they
        do not form one start→end path (a subtour remains)."""
        adj: dict[int, list[int]] = {}
        for k, mult in chosen.items():
            a, b = (int(v) for v in self.edges[k])
            for _ in range(mult):
                adj.setdefault(a, []).append(b)
                adj.setdefault(b, []).append(a)
        start, end = self.inst.start, self.inst.end
        route, cur = [start], start
        total = sum(chosen.values())
        while not (cur == end and len(route) > 1):
            nbrs = adj.get(cur)
            if not nbrs:
                return None
            nxt = nbrs.pop()
            adj[nxt].remove(cur)
            cur = nxt
            route.append(cur)
        return route if len(route) - 1 == total else None

    def restricted(self, keep_edges: np.ndarray, keep_customers: np.ndarray) -> OPGraph:
        """The graph without the edges and customers whose mask is False (and every edge at a dropped
        customer): bound-driven elimination (:mod:`airsurv_opt.solve.op_elimination`)."""
        dropped = self.customers[~keep_customers]
        at_dropped = np.isin(self.edges, dropped).any(axis=1)
        keep = keep_edges & ~at_dropped
        conflicts = self.conflicts[~np.isin(self.conflicts, dropped).any(axis=1)]
        nodes = self.nodes[~np.isin(self.nodes, dropped)]
        return OPGraph(self.inst, nodes, self.customers[keep_customers], self.edges[keep].copy(),
                       self.cost[keep].copy(), conflicts)


def build_op_graph(inst: OPInstance) -> OPGraph:
    """Reach-based preprocessing of ``inst`` (see module docstring)."""
    d, sp, s, e, tmax = inst.dist, inst.shortest, inst.start, inst.end, inst.budget + LENGTH_TOLERANCE
    nodes = np.nonzero(inst.reachable)[0]
    customers = np.array([v for v in nodes if v not in (s, e)], dtype=np.int64)
    a, b = np.triu_indices(len(nodes), k=1)
    a, b = nodes[a], nodes[b]
    # an edge {a, b} on a path: start ⇝ a – b ⇝ end (or reversed); ⇝ at least the shortest-path distance
    keep = np.minimum(sp[s, a] + d[a, b] + sp[b, e], sp[s, b] + d[b, a] + sp[a, e]) <= tmax
    # both a and b on a path: start ⇝ a ⇝ b ⇝ end (or reversed)
    both = np.minimum(sp[s, a] + sp[a, b] + sp[b, e], sp[s, b] + sp[b, a] + sp[a, e]) <= tmax
    edges = np.stack([a[keep], b[keep]], axis=1)
    is_cust = ~np.isin(a, [s, e]) & ~np.isin(b, [s, e])
    conflicts = np.stack([a[~both & is_cust], b[~both & is_cust]], axis=1)
    return OPGraph(inst, nodes, customers, edges, d[edges[:, 0], edges[:, 1]].copy(), conflicts)
