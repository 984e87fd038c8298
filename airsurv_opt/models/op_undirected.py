"""The undirected OP model as backend-neutral data: columns, rows, objective.

The stronger formulation used by the exact backends (Fischetti, Salazar-González &
Toth 1998, undirected form) over the reduced graph of :mod:`op_graph`:

    max   Σ_i s_i y_i                                    objective, cf. (2.27)
    s.t.  x(δ(i)) = 2 y_i            for customers i      degree, cf. (2.29)
          x(δ(start)) = x(δ(end)) = 1 (start ≠ end);  x(δ(start)) = 2 (closed)
          Σ_e d_e x_e ≤ Tmax                              budget (2.30)
          x(δ(S)) ≥ 2 y_k   S ⊆ customers, k ∈ S          GSEC, replaces MTZ (2.31)–(2.32)
          y_i + y_j ≤ 1     if no path start→i→j→end fits the budget   conflict
          x_e ∈ {0,1} ({0,1,2} for start edges of a closed tour), y ∈ {0,1}

Columns are the edge variables x_0..x_{m-1} (in the order of ``graph.edges``)
followed by the customer variables y (in the order of ``graph.customers``); every
column is integer. The GSECs are not rows of the model: a backend separates them
and adds :meth:`OPModel.gsec_row` for each.

The logical rows x_e ≤ y_i of FST98 are not added: the degree rows already imply
x_e ≤ 2 y_i, and with the 2|E| extra rows SCIP's node LPs were ~5x slower
(set_64_1_50: 314 nodes in 20 s and no proof, against a proof in 3.5 s without).
"""

from __future__ import annotations

from collections.abc import Collection
from dataclasses import dataclass

import numpy as np

from airsurv_opt.instances.orienteering import LENGTH_TOLERANCE, OPInstance
from airsurv_opt.models.op_graph import OPGraph, build_op_graph

__all__ = ["OPModel", "Row", "build_op_undirected", "describe_op_graph"]


@dataclass(frozen=True)
class Row:
    """lo ≤ Σ_j coefs[j] · column[cols[j]] ≤ hi; ±inf for a missing side."""

    name: str
    cols: np.ndarray
    coefs: np.ndarray
    lo: float
    hi: float


def _row(name: str, cols, coefs, lo: float = -np.inf, hi: float = np.inf) -> Row:
    return Row(name, np.asarray(cols, dtype=np.int64), np.asarray(coefs, dtype=float), float(lo), float(hi))


@dataclass(frozen=True)
class OPModel:
    """The undirected OP model of one instance (see module docstring)."""

    graph: OPGraph
    names: tuple[str, ...]  # one per column
    lower: np.ndarray
    upper: np.ndarray
    objective: np.ndarray  # maximised, plus the constant ``graph.base_score``
    rows: tuple[Row, ...]  # degree rows, the budget row, conflict rows
    y_col: dict[int, int]  # customer → its column

    @property
    def n_edges(self) -> int:
        return len(self.graph.edges)

    @property
    def n_cols(self) -> int:
        return len(self.names)

    def gsec_row(self, subset: Collection[int], k: int) -> Row:
        """GSEC x(E(S)) ≤ Σ_{i∈S∖{k}} y_i, or the equivalent x(δ(S)) ≥ 2 y_k (the degree rows make them
        one inequality; replaces (2.31)–(2.32)): whichever form has fewer non-zeros, since dense cut rows
        slow every LP of the search."""
        inner, boundary = self.graph.inner_edges(subset), self.graph.boundary_edges(subset)
        if len(boundary) + 1 < len(inner) + len(subset) - 1:
            return _row("gsec", list(boundary) + [self.y_col[int(k)]], [1.0] * len(boundary) + [-2.0], lo=0.0)
        ys = [self.y_col[int(i)] for i in subset if i != k]
        return _row("gsec", list(inner) + ys, [1.0] * len(inner) + [-1.0] * len(ys), hi=0.0)

    def point(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Split column values into x (per edge) and y (per point, 1 off the customers)."""
        values = np.asarray(values, dtype=float)
        y = np.ones(self.graph.inst.n)
        y[self.graph.customers] = values[self.n_edges:]
        return values[: self.n_edges], y

    def route(self, values: np.ndarray) -> list[int] | None:
        """The start→end route of integer column values; None if they hold a subtour."""
        chosen = {k: int(round(v)) for k, v in enumerate(values[: self.n_edges]) if v > 0.5}
        return self.graph.route_from_edges(chosen)

    def start_values(self, route: list[int]) -> np.ndarray | None:
        """Column values of ``route`` (a MIP start); None if it uses a dropped edge."""
        col = np.zeros(self.n_cols)
        for a, b in zip(route[:-1], route[1:]):
            k = self.graph.edge_id(a, b)
            if k is None:
                return None
            col[k] += 1
        for i in set(route):
            if i in self.y_col:
                col[self.y_col[i]] = 1
        return col


def _degree_rows(graph: OPGraph, y_col: dict[int, int]) -> list[Row]:
    """x(δ(i)) = 2 y_i for customers (cf. (2.29)); 1 at start/end, 2 at a closed tour's base."""
    rows = []
    for v in graph.nodes:
        inc = list(graph.incidence[int(v)])
        if int(v) in y_col:
            rows.append(_row(f"deg_{v}", inc + [y_col[int(v)]], [1.0] * len(inc) + [-2.0], 0.0, 0.0))
        else:
            deg = 2.0 if graph.inst.closed else 1.0
            rows.append(_row(f"deg_{v}", inc, [1.0] * len(inc), deg, deg))
    return rows


def _edge_upper(graph: OPGraph) -> np.ndarray:
    """2 for an edge between the base and a customer of a closed tour (out and back), else 1."""
    at_base = (graph.edges == graph.inst.start).any(axis=1)
    return np.where(at_base & graph.inst.closed, 2.0, 1.0)


def build_op_undirected(inst: OPInstance) -> OPModel:
    """Preprocess ``inst`` (:func:`build_op_graph`) and describe its undirected OP model."""
    return describe_op_graph(build_op_graph(inst))


def describe_op_graph(graph: OPGraph) -> OPModel:
    """The undirected OP model over ``graph`` (the preprocessed graph, or a restriction of it)."""
    inst = graph.inst
    m = len(graph.edges)
    y_col = {int(i): m + j for j, i in enumerate(graph.customers)}
    names = tuple(f"x_{a}_{b}" for a, b in graph.edges) + tuple(f"y_{i}" for i in y_col)
    upper = np.concatenate([_edge_upper(graph), np.ones(len(y_col))])
    objective = np.concatenate([np.zeros(m), inst.score_array[graph.customers]])  # cf. (2.27)
    budget = _row("budget", np.arange(m), graph.cost, hi=inst.budget + LENGTH_TOLERANCE)  # (2.30)
    conflicts = [_row(f"conflict_{a}_{b}", [y_col[int(a)], y_col[int(b)]], [1.0, 1.0], hi=1.0)
                 for a, b in graph.conflicts]
    rows = tuple(_degree_rows(graph, y_col) + [budget] + conflicts)
    return OPModel(graph, names, np.zeros(len(names)), upper, objective, rows, y_col)
