"""The centerline graph: densely sampled polylines joined at junctions, with fast vectorised queries.

Every edge is a polyline from one node to another, sampled at most ``spacing_mm`` apart, both end nodes
included exactly. A point on the graph is addressed by ``(edge, s)``: the edge index and the arc length
[mm] from the edge's first node. Queries accept one point ``(2,)`` or many ``(K, 2)``:

- :meth:`CenterlineGraph.closest` -- closest point on the centerlines, its edge, arc length and distance;
- :meth:`CenterlineGraph.path_length` -- distance along the graph between the centerline points closest
  to two query points (shortest route through the junctions);
- :meth:`CenterlineGraph.position`, :meth:`heading`, :meth:`radius` -- at ``(edge, s)``.

Closest points come from a KD-tree over all samples, refined by projection onto the two segments next to
the nearest sample, so the distance is exact up to the polyline itself.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import shortest_path
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Edge:
    """One centerline polyline between two graph nodes."""

    name: str
    vessel: str
    start: int
    """Index of the node at s = 0."""
    end: int
    """Index of the node at s = length."""
    diameter_mm: float
    points: np.ndarray
    """(N, 2) samples [mm], first at node ``start``, last at node ``end``."""

    @property
    def arc_length(self) -> np.ndarray:
        """(N,) cumulative arc length of the samples from the start node [mm]."""
        steps = np.linalg.norm(np.diff(self.points, axis=0), axis=1)
        return np.concatenate([[0.0], np.cumsum(steps)])

    @property
    def length_mm(self) -> float:
        """Polyline length [mm]."""
        return float(self.arc_length[-1])


@dataclass(frozen=True)
class ClosestPoints:
    """Result of :meth:`CenterlineGraph.closest`; arrays have one entry per query point."""

    edge: np.ndarray
    """(K,) edge index."""
    s_mm: np.ndarray
    """(K,) arc length along that edge [mm]."""
    point_mm: np.ndarray
    """(K, 2) the closest centerline point [mm]."""
    distance_mm: np.ndarray
    """(K,) distance from the query point to it [mm]."""


class CenterlineGraph:
    """Centerlines of a vessel tree as a graph of dense polylines.

    :param node_names: names of the junction and end nodes.
    :param node_points: (M, 2) node positions [mm].
    :param edges: the polylines between nodes.
    """

    def __init__(self, node_names: list[str], node_points: np.ndarray, edges: list[Edge]) -> None:
        self.node_names = list(node_names)
        self.node_points = np.asarray(node_points, dtype=float)
        self.edges = list(edges)
        self._arc = [e.arc_length for e in self.edges]
        self.lengths_mm = np.array([a[-1] for a in self._arc])
        self._samples = np.concatenate([e.points for e in self.edges])
        self._sample_edge = np.concatenate([np.full(len(e.points), i) for i, e in enumerate(self.edges)])
        self._sample_s = np.concatenate(self._arc)
        first = np.cumsum([0] + [len(e.points) for e in self.edges])
        self._first, self._last = first[:-1], first[1:] - 1
        self._tree = cKDTree(self._samples)
        # Plain lists for the one-point query: indexing them is far cheaper than indexing arrays.
        self._sample_list, self._sample_s_list = self._samples.tolist(), self._sample_s.tolist()
        self._sample_bounds = np.stack([self._sample_edge, self._first[self._sample_edge],
                                        self._last[self._sample_edge]], axis=1).tolist()  # edge, its first, last sample
        self._node_distance = self._all_pairs_node_distance()

    # ---------------------------------------------------------------- construction helpers
    def _all_pairs_node_distance(self) -> np.ndarray:
        n = len(self.node_names)
        rows = [e.start for e in self.edges] + [e.end for e in self.edges]
        cols = [e.end for e in self.edges] + [e.start for e in self.edges]
        weights = np.concatenate([self.lengths_mm, self.lengths_mm])
        graph = csr_matrix((weights, (rows, cols)), shape=(n, n))
        return shortest_path(graph, method="D", directed=False)

    @property
    def samples_mm(self) -> np.ndarray:
        """(N, 2) every centerline sample of every edge [mm] (junction nodes appear once per edge)."""
        return self._samples

    def edge_index(self, name: str) -> int:
        """Index of the edge called ``name``."""
        for i, edge in enumerate(self.edges):
            if edge.name == name:
                return i
        raise KeyError(f"no centerline edge named {name!r}")

    def node_index(self, name: str) -> int:
        """Index of the node called ``name``."""
        return self.node_names.index(name)

    # ---------------------------------------------------------------- queries
    def closest(self, points: np.ndarray) -> ClosestPoints:
        """Closest centerline point to each of ``points`` ((2,) or (K, 2) [mm])."""
        q = np.atleast_2d(np.asarray(points, dtype=float))
        if len(q) == 1:
            return self._closest_one(float(q[0, 0]), float(q[0, 1]))
        _, nearest = self._tree.query(q)
        edge = self._sample_edge[nearest]
        last_sample = len(self._samples) - 1
        best_d = np.linalg.norm(self._samples[nearest] - q, axis=1)
        best_a, best_t = nearest.copy(), np.zeros(len(q))
        # Refine on the segments before and after the nearest sample, within its own edge.
        for a in (nearest - 1, nearest):
            valid = (a >= self._first[edge]) & (a + 1 <= self._last[edge])
            a = np.where(valid, a, nearest)
            pa, seg = self._samples[a], self._samples[np.minimum(a + 1, last_sample)] - self._samples[a]
            seg_len2 = np.maximum(np.einsum("ij,ij->i", seg, seg), 1e-300)
            t = np.clip(np.einsum("ij,ij->i", q - pa, seg) / seg_len2, 0.0, 1.0)
            d = np.linalg.norm(pa + t[:, None] * seg - q, axis=1)
            better = valid & (d < best_d)
            best_d = np.where(better, d, best_d)
            best_a = np.where(better, a, best_a)
            best_t = np.where(better, t, best_t)
        seg = self._samples[np.minimum(best_a + 1, last_sample)] - self._samples[best_a]
        point = self._samples[best_a] + best_t[:, None] * seg
        s = self._sample_s[best_a] + best_t * np.linalg.norm(seg, axis=1)
        return ClosestPoints(edge, s, point, best_d)

    def _closest_one(self, x: float, y: float) -> ClosestPoints:
        """:meth:`closest` of one point in scalar arithmetic: the same operations in the same order (so
        the same bits, tested), without the cost of some forty array operations on arrays of one.
        The env asks this once per step."""
        nearest = int(self._tree.query((x, y))[1])
        edge, first, last = self._sample_bounds[nearest]
        samples = self._sample_list
        px, py = samples[nearest]
        dx, dy = px - x, py - y
        best_d, best_a, best_t = math.sqrt(dx * dx + dy * dy), nearest, 0.0
        for a in (nearest - 1, nearest):  # the segments before and after the nearest sample, in its edge
            if not (first <= a and a + 1 <= last):
                continue
            (ax, ay), (bx, by) = samples[a], samples[a + 1]
            sx, sy = bx - ax, by - ay
            t = min(max(((x - ax) * sx + (y - ay) * sy) / max(sx * sx + sy * sy, 1e-300), 0.0), 1.0)
            dx, dy = ax + t * sx - x, ay + t * sy - y
            d = math.sqrt(dx * dx + dy * dy)
            if d < best_d:
                best_d, best_a, best_t = d, a, t
        (ax, ay), (bx, by) = samples[best_a], samples[min(best_a + 1, len(samples) - 1)]
        sx, sy = bx - ax, by - ay
        s = self._sample_s_list[best_a] + best_t * math.sqrt(sx * sx + sy * sy)
        return ClosestPoints(np.array([edge]), np.array([s]), np.array([[ax + best_t * sx, ay + best_t * sy]]),
                             np.array([best_d]))

    def distance(self, points: np.ndarray) -> np.ndarray:
        """Distance [mm] from each point to the closest centerline point."""
        return self.closest(points).distance_mm

    def graph_distance(self, edge_a: np.ndarray, s_a: np.ndarray, edge_b: np.ndarray, s_b: np.ndarray) -> np.ndarray:
        """Shortest distance along the graph [mm] between ``(edge_a, s_a)`` and ``(edge_b, s_b)`` (broadcast)."""
        edge_a, edge_b = np.asarray(edge_a, dtype=int), np.asarray(edge_b, dtype=int)
        s_a, s_b = np.asarray(s_a, dtype=float), np.asarray(s_b, dtype=float)
        starts = np.array([e.start for e in self.edges])
        ends = np.array([e.end for e in self.edges])
        # Leave edge a through either of its nodes, enter edge b through either of its nodes.
        exits = ((starts[edge_a], s_a), (ends[edge_a], self.lengths_mm[edge_a] - s_a))
        entries = ((starts[edge_b], s_b), (ends[edge_b], self.lengths_mm[edge_b] - s_b))
        best = np.where(edge_a == edge_b, np.abs(s_a - s_b), np.inf)
        for node_a, to_a in exits:
            for node_b, to_b in entries:
                best = np.minimum(best, to_a + self._node_distance[node_a, node_b] + to_b)
        return best

    def path_length(self, a: np.ndarray, b: np.ndarray) -> np.ndarray | float:
        """Path length [mm] along the centerlines between the points closest to ``a`` and to ``b``.

        ``a`` and ``b`` are (2,) or (K, 2) and broadcast; a scalar comes back for two single points.
        """
        ca, cb = self.closest(a), self.closest(b)
        result = self.graph_distance(ca.edge, ca.s_mm, cb.edge, cb.s_mm)
        single = np.ndim(a) == 1 and np.ndim(b) == 1
        return float(result[0]) if single else result

    def position(self, edge: int, s_mm: float | np.ndarray) -> np.ndarray:
        """Point(s) [mm] at arc length ``s_mm`` along ``edge`` (clipped to the edge)."""
        arc, pts = self._arc[edge], self.edges[edge].points
        s = np.clip(np.asarray(s_mm, dtype=float), 0.0, arc[-1])
        return np.stack([np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])], axis=-1)

    def heading(self, edge: int, s_mm: float | np.ndarray) -> np.ndarray:
        """Unit tangent(s) at ``s_mm`` along ``edge``, pointing from its start node to its end node."""
        arc, pts = self._arc[edge], self.edges[edge].points
        i = np.clip(np.searchsorted(arc, np.asarray(s_mm, dtype=float), side="right") - 1, 0, len(arc) - 2)
        tangent = pts[i + 1] - pts[i]
        return tangent / np.linalg.norm(tangent, axis=-1, keepdims=True)

    def radius(self, edge: int) -> float:
        """Lumen radius [mm] of the vessel ``edge`` belongs to."""
        return self.edges[edge].diameter_mm / 2.0
