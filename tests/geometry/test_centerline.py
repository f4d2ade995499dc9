"""The centerline graph on hand-made graphs with known answers, and against brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point

from guidewire.geometry import CenterlineGraph, Edge

SPACING = 0.005  # mm; chords of a 5 mm arc then differ from the arc by < 1e-7 relative


def _line(a, b, spacing=SPACING):
    n = math.ceil(math.dist(a, b) / spacing)
    return np.linspace(a, b, n + 1)


def _arc(center, radius, start_rad, end_rad, spacing=SPACING):
    n = math.ceil(abs(end_rad - start_rad) * radius / spacing)
    t = np.linspace(start_rad, end_rad, n + 1)
    return np.stack([center[0] + radius * np.cos(t), center[1] + radius * np.sin(t)], axis=1)


@pytest.fixture(scope="module")
def graph() -> CenterlineGraph:
    """A (0,0) -- 10 mm straight -- B (10,0); B -- quarter arc r=5 -- C (15,5); B -- 20 mm down -- D."""
    nodes = ["A", "B", "C", "D"]
    points = np.array([[0, 0], [10, 0], [15, 5], [10, -20]], dtype=float)
    edges = [
        Edge("AB", "trunk", 0, 1, 2.0, _line((0, 0), (10, 0))),
        Edge("BC", "curve", 1, 2, 2.0, _arc((10, 5), 5.0, -math.pi / 2, 0.0)),
        Edge("BD", "down", 1, 3, 2.0, _line((10, 0), (10, -20))),
    ]
    return CenterlineGraph(nodes, points, edges)


def test_path_length_straight_plus_arc(graph):
    expected = 10.0 + math.pi / 2 * 5.0
    assert graph.path_length(np.array([0.0, 0.0]), np.array([15.0, 5.0])) == pytest.approx(expected, rel=1e-6)


def test_path_length_through_the_junction(graph):
    # From the middle of the arc (45 deg) to 7 mm down the other branch: arc 5*pi/4 + 7.
    mid_arc = np.array([10 + 5 * math.cos(-math.pi / 4), 5 + 5 * math.sin(-math.pi / 4)])
    expected = 5.0 * math.pi / 4 + 7.0
    assert graph.path_length(mid_arc, np.array([10.0, -7.0])) == pytest.approx(expected, rel=1e-6)


def test_path_length_same_edge_and_symmetry(graph):
    a, b = np.array([2.0, 0.0]), np.array([7.5, 0.0])
    assert graph.path_length(a, b) == pytest.approx(5.5, rel=1e-9)
    assert graph.path_length(b, a) == pytest.approx(5.5, rel=1e-9)
    assert graph.path_length(a, a) == pytest.approx(0.0, abs=1e-12)


def test_path_length_projects_off_centerline_points(graph):
    # A point 0.7 mm beside the trunk counts from its closest centerline point.
    assert graph.path_length(np.array([3.0, 0.7]), np.array([10.0, -4.0])) == pytest.approx(7.0 + 4.0, rel=1e-9)


def test_path_length_vectorised_matches_single(graph, rng=np.random.default_rng(1)):
    a = rng.uniform([-1, -21], [16, 6], size=(50, 2))
    b = rng.uniform([-1, -21], [16, 6], size=(50, 2))
    many = graph.path_length(a, b)
    single = [graph.path_length(p, q) for p, q in zip(a, b)]
    np.testing.assert_allclose(many, single, rtol=0, atol=1e-12)


def test_closest_point_edge_and_arc_length(graph):
    c = graph.closest(np.array([[4.0, 0.3], [10.2, -12.0]]))
    assert c.edge.tolist() == [0, 2]
    np.testing.assert_allclose(c.s_mm, [4.0, 12.0], atol=1e-9)
    np.testing.assert_allclose(c.distance_mm, [0.3, 0.2], atol=1e-9)
    np.testing.assert_allclose(c.point_mm, [[4.0, 0.0], [10.0, -12.0]], atol=1e-9)


def test_position_and_heading(graph):
    np.testing.assert_allclose(graph.position(2, 5.0), [10.0, -5.0], atol=1e-12)
    np.testing.assert_allclose(graph.heading(2, 5.0), [0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(graph.heading(0, 3.0), [1.0, 0.0], atol=1e-12)
    assert graph.radius(1) == 1.0


def test_closest_distance_against_brute_force(arch, params):
    """On the arch: exact against shapely's polyline distance, within half the spacing of brute force."""
    rng = np.random.default_rng(7)
    lo, hi = arch.walls[0].min(axis=0), arch.walls[0].max(axis=0)
    q = rng.uniform(lo, hi, size=(1500, 2))
    q = q[arch.contains(q)]
    assert len(q) > 200
    ours = arch.centerlines.distance(q)
    lines = [LineString(e.points) for e in arch.centerlines.edges]
    exact = np.array([min(line.distance(Point(p)) for line in lines) for p in q])
    samples = arch.centerlines.samples_mm
    brute = np.min(np.linalg.norm(q[:, None, :] - samples[None, :, :], axis=2), axis=1)
    np.testing.assert_allclose(ours, exact, atol=1e-9)
    assert np.all(ours <= brute + 1e-12)
    assert np.max(brute - ours) < params.geometry.spacing_mm / 2


def test_one_point_gives_the_same_bits_as_a_batch(arch, graph):
    """The env's one-point query takes a scalar path: it must agree bit for bit with the batch path, on
    random points, points near the samples, the samples themselves and the ends of edges."""
    rng = np.random.default_rng(11)
    for g in (arch.centerlines, graph):
        samples = g.samples_mm
        lo, hi = samples.min(axis=0) - 10.0, samples.max(axis=0) + 10.0
        q = np.concatenate([rng.uniform(lo, hi, size=(1500, 2)), samples[::7] + rng.normal(0, 0.2, samples[::7].shape),
                            samples[::13], g.node_points])
        batch = g.closest(q)
        for i, point in enumerate(q):
            one = g.closest(point)
            assert one.edge.shape == (1,) and one.point_mm.shape == (1, 2)
            assert (one.edge[0], one.s_mm[0], one.distance_mm[0]) == (batch.edge[i], batch.s_mm[i], batch.distance_mm[i])
            assert one.point_mm[0].tolist() == batch.point_mm[i].tolist()
