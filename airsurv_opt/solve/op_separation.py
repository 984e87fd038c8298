"""Separation of generalized subtour elimination constraints (GSEC) for the OP.

Given an LP point (x on the edges of an :class:`OPGraph`, y on its points), find sets
S of customers and k ∈ S with x(δ(S)) < 2 y_k:

* integer or fractional points alike: connected components of the support graph that
  do not contain the depot (igraph's; cheap, exact for integer points);
* fractional points: the minimum depot–k cut of every customer k, with the start and end
  merged into one depot, read off the Gomory–Hu tree of the support graph (igraph's, in C:
  one call instead of a max-flow per customer; each cut's violation re-checked).

Written here because no library offers GSEC separation; the cut tree is igraph's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from airsurv_opt.models.op_graph import OPGraph

EPS = 1e-6


@dataclass(frozen=True)
class GSEC:
    """x(δ(S)) ≥ 2 y_k, written as x(E(S)) ≤ Σ_{i∈S\\{k}} y_i."""

    subset: tuple[int, ...]
    k: int

    def violation(self, graph: OPGraph, x: np.ndarray, y: np.ndarray) -> float:
        inner = graph.inner_edges(self.subset)
        return float(x[inner].sum() - (y[list(self.subset)].sum() - y[self.k]))


def _support(graph: OPGraph, x: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Edges with x > tol, start and end merged (end relabelled as start)."""
    inst = graph.inst
    sel = x > tol
    a, b = graph.edges[sel, 0].copy(), graph.edges[sel, 1].copy()
    a[a == inst.end] = inst.start
    b[b == inst.end] = inst.start
    keep = a != b
    return a[keep], b[keep], x[sel][keep]


def component_cuts(graph: OPGraph, x: np.ndarray, y: np.ndarray, tol: float = EPS) -> list[GSEC]:
    """GSECs from support-graph components that miss the depot."""
    import igraph

    a, b, _ = _support(graph, x, tol)
    labels = np.asarray(igraph.Graph(n=graph.inst.n, edges=list(zip(a.tolist(), b.tolist())))
                        .connected_components().membership)
    depot_label = labels[graph.inst.start]
    cuts = []
    for lab in np.unique(labels[graph.customers]):
        if lab == depot_label:
            continue
        subset = graph.customers[labels[graph.customers] == lab]
        k = int(subset[np.argmax(y[subset])])
        cut = GSEC(tuple(int(v) for v in subset), k)
        if y[k] > tol and cut.violation(graph, x, y) > tol:
            cuts.append(cut)
    return cuts


def mincut_cuts(graph: OPGraph, x: np.ndarray, y: np.ndarray, *, tol: float = EPS, max_cuts: int = 100) -> list[GSEC]:
    """GSECs from the Gomory–Hu tree of the support graph (start and end merged): every tree edge of
    value f splits off a set S away from the depot, and x(δ(S)) = f < 2 y_k for some k ∈ S is a violated
    GSEC; the minimum depot–k cut of every k is among these, so the separation is exact.  Most violated
    first, at most ``max_cuts``."""
    import igraph  # C: the n − 1 max-flows of Gusfield's algorithm in one call

    n, depot = graph.inst.n, graph.inst.start
    a, b, w = _support(graph, x, 1e-9)
    tree = igraph.Graph(n=n, edges=list(zip(a.tolist(), b.tolist()))).gomory_hu_tree(capacity=w.tolist())
    order, _, parent = tree.bfs(depot)
    parent[depot] = -1
    up_flow = [0.0] * n  # the value of the tree edge from v to its parent
    for (u, v), f in zip(tree.get_edgelist(), tree.es["flow"]):
        up_flow[u if parent[u] == v else v] = f
    customers = set(graph.customers.tolist())
    yl = y.tolist()
    best = [(yl[v], v) if v in customers else (-1.0, -1) for v in range(n)]  # the subtree's largest y_k
    children: list[list[int]] = [[] for _ in range(n)]
    candidates = []
    for v in reversed(order):  # children before parents
        p = parent[v]
        if p < 0:
            continue
        children[p].append(v)
        if best[v][1] >= 0 and 2 * best[v][0] - up_flow[v] > tol:
            candidates.append(v)
        best[p] = max(best[p], best[v])
    found = []
    for v in candidates:
        subset = sorted(c for c in _subtree(children, v) if c in customers)
        cut = GSEC(tuple(subset), best[v][1])
        violation = cut.violation(graph, x, y)  # re-checked on the model's edges (the tree drops x ≤ 1e-9)
        if violation > tol:
            found.append((violation, cut))
    found.sort(key=lambda vc: -vc[0])
    return [cut for _, cut in found[:max_cuts]]


def _subtree(children: list[list[int]], root: int) -> list[int]:
    out = [root]
    for v in out:
        out.extend(children[v])
    return out


def separate(graph: OPGraph, x: np.ndarray, y: np.ndarray, *, fractional: bool = True, tol: float = EPS) -> list[GSEC]:
    """Violated GSECs at (x, y): the components that miss the depot, and with ``fractional`` the min cuts
    of the Gomory–Hu tree as well (one round then cuts every subtour and every weakly connected set: fewer
    LP re-solves than components first)."""
    cuts = component_cuts(graph, x, y, tol)
    if fractional:
        known = {c.subset for c in cuts}
        cuts += [c for c in mincut_cuts(graph, x, y, tol=tol) if c.subset not in known]
    return cuts
