"""No-fly zones by visibility graph (thesis Appendix A, (2.38)).

Appendix A adds vertices "on the border or outside but close to the border of each
no-fly zone" and penalises with -M every edge whose straight segment crosses a
zone (2.38). Here the penalty is applied on the graph itself: the visibility graph
has the points of interest/bases and the slightly inflated zone corners as nodes,
and an edge only where the straight segment does not enter a zone's interior (the
edges with q_ij = -M of (2.38) are left out, which is the M -> infinity limit). The
shortest path in that graph is the leg d_ij of Table 2.1 ("travel distance by the
shortest path"), so a path of cells flown along these legs never crosses a zone.
"""

from __future__ import annotations

from collections.abc import Sequence

import networkx as nx
import numpy as np
from shapely.geometry import LineString, Polygon
from shapely.prepared import prep

#: Zone corners are moved this far (km) outward so legs along the border stay outside.
INFLATE_KM = 1e-3


def visibility_shortest_paths(
    points: np.ndarray, zones: list[Polygon]
) -> tuple[np.ndarray, dict[tuple[int, int], list[tuple[float, float]]]]:
    """Distances and node sequences of shortest zone-avoiding legs between ``points``.

    Returns ``(dist, legs)``: ``dist[i, j]`` in the points' unit and ``legs[(i, j)]``
    the list of intermediate corner coordinates (empty for a straight leg); only
    non-straight legs are stored.
    """
    n = len(points)
    if not zones:
        d = np.sqrt(((points[:, None, :] - points[None, :, :]) ** 2).sum(axis=2))
        return d, {}
    corners = []
    for z in zones:
        big = z.buffer(INFLATE_KM, join_style=2)
        corners.extend(list(big.exterior.coords)[:-1])
    nodes = [tuple(map(float, p)) for p in points] + [tuple(map(float, c)) for c in corners]
    interiors = [prep(z.buffer(-1e-6)) for z in zones]
    g = nx.Graph()
    g.add_nodes_from(range(len(nodes)))
    for i in range(len(nodes)):
        for j in range(i + 1, len(nodes)):
            seg = LineString([nodes[i], nodes[j]])
            if any(z.intersects(seg) for z in interiors):
                continue
            g.add_edge(i, j, weight=float(np.hypot(nodes[i][0] - nodes[j][0], nodes[i][1] - nodes[j][1])))
    dist = np.full((n, n), np.inf)
    legs: dict[tuple[int, int], list[tuple[float, float]]] = {}
    for i in range(n):
        lengths, paths = nx.single_source_dijkstra(g, i, weight="weight")
        for j in range(n):
            if j in lengths:
                dist[i, j] = lengths[j]
                via = paths[j][1:-1]
                if via:
                    legs[(i, j)] = [nodes[k] for k in via]
    return dist, legs


def path_polyline(coords: np.ndarray, legs: dict, nodes: list[int]) -> list[tuple[float, float]]:
    """The flown polyline through node indices ``nodes`` (corners of detours included)."""
    out = [tuple(coords[nodes[0]])]
    for a, b in zip(nodes[:-1], nodes[1:]):
        out.extend(legs.get((a, b), []))
        out.append(tuple(coords[b]))
    return out


def polyline_crosses(polyline: Sequence[tuple[float, float]], zones: list[Polygon]) -> bool:
    """True when a polyline enters the interior of any zone (used by tests/evaluator)."""
    if len(polyline) < 2:
        return False
    line = LineString(polyline)
    return any(line.intersects(z.buffer(-1e-6)) for z in zones)
