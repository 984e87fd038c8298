"""Reach-based preprocessing of an OP instance: the reduced graph of the exact models.

Every point i with d(start,i) + d(i,end) > Tmax is dropped, and every edge {i,j}
that lies on no start→…→end path within the budget (triangle inequality: the
shortest such path is start→i→j→end or start→j→i→end). A pair of customers
without such an edge cannot both be visited: a conflict. The model over this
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


def build_op_graph(inst: OPInstance) -> OPGraph:
    """Reach-based preprocessing of ``inst`` (see module docstring)."""
    d, s, e, tmax = inst.dist, inst.start, inst.end, inst.budget + LENGTH_TOLERANCE
    nodes = np.nonzero(inst.reachable)[0]
    customers = np.array([v for v in nodes if v not in (s, e)], dtype=np.int64)
    a, b = np.triu_indices(len(nodes), k=1)
    a, b = nodes[a], nodes[b]
    shortest = np.minimum(d[s, a] + d[a, b] + d[b, e], d[s, b] + d[b, a] + d[a, e])
    keep = shortest <= tmax
    edges = np.stack([a[keep], b[keep]], axis=1)
    is_cust = ~np.isin(a, [s, e]) & ~np.isin(b, [s, e])
    conflicts = np.stack([a[~keep & is_cust], b[~keep & is_cust]], axis=1)
    return OPGraph(inst, nodes, customers, edges, d[edges[:, 0], edges[:, 1]].copy(), conflicts)
