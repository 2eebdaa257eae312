"""Tests of the exact Euclidean Steiner tree solver (`swarm_eval.scoring.steiner`).

Expected values come from closed forms (Fermat point, square, regular hexagon), geometry
arguments (collinear points, angles >= 120 degrees, terminals on an optimal tree), the Steiner
ratio bounds and an independent brute force: every full topology, its Steiner points optimised
by the Weiszfeld / Smith iteration, which lets them collapse onto terminals (every SMT is a
degenerate full topology).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_eval.scoring.steiner import (
    MAX_TERMINALS,
    SteinerTree,
    mst_length,
    steiner_length,
    steiner_tree,
)

SQRT3 = math.sqrt(3.0)


def _nodes(points: np.ndarray, tree: SteinerTree) -> np.ndarray:
    return np.vstack([np.asarray(points, dtype=float).reshape(-1, 2), tree.steiner_points])


def _assert_valid_tree(points: np.ndarray, tree: SteinerTree) -> None:
    """A tree spanning terminals + Steiner points; 120 degrees at every Steiner point."""
    nodes = _nodes(points, tree)
    n, m = len(points), len(nodes)
    assert tree.steiner_points.shape == (m - n, 2)
    assert tree.edges.shape == (max(m - 1, 0), 2)
    assert tree.edges.dtype.kind == "i"
    parent = list(range(m))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for a, b in tree.edges:
        assert 0 <= a < m and 0 <= b < m and a != b
        ra, rb = root(a), root(b)
        assert ra != rb, "cycle"
        parent[ra] = rb
    assert len({root(i) for i in range(m)}) <= 1, "not connected"
    lengths = np.linalg.norm(nodes[tree.edges[:, 0]] - nodes[tree.edges[:, 1]], axis=1)
    assert tree.length == pytest.approx(lengths.sum(), rel=1e-12, abs=1e-12)
    for s in range(n, m):
        ends = np.concatenate(
            [tree.edges[tree.edges[:, 0] == s, 1], tree.edges[tree.edges[:, 1] == s, 0]]
        )
        assert len(ends) == 3, "Steiner point of degree != 3"
        directions = nodes[ends] - nodes[s]
        angles = np.sort(np.arctan2(directions[:, 1], directions[:, 0]))
        gaps = np.diff(np.append(angles, angles[0] + 2.0 * math.pi))
        np.testing.assert_allclose(gaps, 2.0 * math.pi / 3.0, atol=1e-6)


def _full_topologies(n: int) -> np.ndarray:
    """All (2n-5)!! full topologies: (T, 2n-3, 2) edges, Steiner points numbered n..2n-3."""
    out = []

    def grow(edges: list[tuple[int, int]], k: int) -> None:
        if k == n:
            out.append(edges)
            return
        s = n + k - 2
        for i, (a, b) in enumerate(edges):
            grow(edges[:i] + edges[i + 1 :] + [(a, s), (s, b), (s, k)], k + 1)

    grow([(0, n), (1, n), (2, n)], 3)
    return np.array(out)


def _brute_force(points: np.ndarray, iterations: int = 1500) -> float:
    """Min over full topologies of the Weiszfeld-optimised tree length."""
    n = len(points)
    edges = _full_topologies(n)
    count = len(edges)
    x = np.empty((count, 2 * n - 2, 2))
    x[:, :n] = points
    x[:, n:] = points.mean(axis=0)
    rows = np.arange(count)[:, None]
    for _ in range(iterations):
        d = np.linalg.norm(x[rows, edges[..., 0]] - x[rows, edges[..., 1]], axis=-1)
        w = 1.0 / np.maximum(d, 1e-14)
        lap = np.zeros((count, n - 2, n - 2))
        rhs = np.zeros((count, n - 2, 2))
        for u, v in ((edges[..., 0], edges[..., 1]), (edges[..., 1], edges[..., 0])):
            t, k = np.nonzero(u >= n)
            su, sv = u[t, k] - n, v[t, k]
            np.add.at(lap, (t, su, su), w[t, k])
            inner = sv >= n
            np.add.at(lap, (t[inner], su[inner], sv[inner] - n), -w[t, k][inner])
            np.add.at(rhs, (t[~inner], su[~inner]), w[t, k][~inner, None] * points[sv[~inner]])
        x[:, n:] = np.linalg.solve(lap, rhs)
    lengths = np.linalg.norm(x[rows, edges[..., 0]] - x[rows, edges[..., 1]], axis=-1).sum(axis=1)
    return float(lengths.min())


def _fermat_length(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """SMT of a triangle with angles < 120 deg: L^2 = (a^2 + b^2 + c^2) / 2 + 2 sqrt(3) area."""
    sides = [np.linalg.norm(b - c), np.linalg.norm(c - a), np.linalg.norm(a - b)]
    u, v = b - a, c - a
    area = 0.5 * abs(u[0] * v[1] - u[1] * v[0])
    return math.sqrt(sum(s * s for s in sides) / 2.0 + 2.0 * SQRT3 * area)


def _max_angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    def angle(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        u, v = q - p, r - p
        return math.acos(np.clip(u @ v / (np.linalg.norm(u) * np.linalg.norm(v)), -1.0, 1.0))

    return max(angle(a, b, c), angle(b, c, a), angle(c, a, b))


def _regular_polygon(k: int, side: float = 1.0) -> np.ndarray:
    angles = 2.0 * math.pi * np.arange(k) / k
    radius = side / (2.0 * math.sin(math.pi / k))
    return radius * np.column_stack([np.cos(angles), np.sin(angles)])


def test_equilateral_triangle() -> None:
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, SQRT3 / 2.0]])
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(SQRT3, rel=1e-12)
    assert tree.steiner_points.shape == (1, 2)
    np.testing.assert_allclose(tree.steiner_points[0], points.mean(axis=0), atol=1e-12)
    _assert_valid_tree(points, tree)


def test_unit_square() -> None:
    points = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(1.0 + SQRT3, rel=1e-12)
    assert tree.steiner_points.shape == (2, 2)
    _assert_valid_tree(points, tree)


def test_regular_hexagon_is_its_mst() -> None:
    """Regular n-gons with n >= 6: the SMT is the perimeter minus one side (length 5 here)."""
    points = _regular_polygon(6)
    assert steiner_length(points) == pytest.approx(5.0, rel=1e-12)


def test_regular_pentagon_matches_brute_force() -> None:
    points = _regular_polygon(5)
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(_brute_force(points), abs=1e-6)
    assert tree.length < 4.0 - 0.1  # well below the MST (4 sides)
    _assert_valid_tree(points, tree)


@pytest.mark.parametrize("degrees", [120.0, 150.0, 179.0])
def test_triangle_with_wide_angle_has_no_steiner_point(degrees: float) -> None:
    theta = math.radians(degrees)
    points = np.array([[0.0, 0.0], [2.0, 0.0], [1.5 * math.cos(theta), 1.5 * math.sin(theta)]])
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(3.5, rel=1e-12)
    assert len(tree.steiner_points) == 0
    _assert_valid_tree(points, tree)


def test_triangle_just_below_120_degrees_has_a_steiner_point() -> None:
    theta = math.radians(119.0)
    points = np.array([[0.0, 0.0], [2.0, 0.0], [1.5 * math.cos(theta), 1.5 * math.sin(theta)]])
    tree = steiner_tree(points)
    assert len(tree.steiner_points) == 1
    assert tree.length == pytest.approx(_fermat_length(*points), rel=1e-12)
    assert tree.length < 3.5
    _assert_valid_tree(points, tree)


def test_random_triangles_match_the_fermat_point_formula() -> None:
    rng = np.random.default_rng(3)
    checked = 0
    while checked < 50:
        points = rng.normal(size=(3, 2))
        if _max_angle(*points) > math.radians(119.9):
            continue
        tree = steiner_tree(points)
        assert tree.length == pytest.approx(_fermat_length(*points), rel=1e-11)
        assert len(tree.steiner_points) == 1
        checked += 1


def test_collinear_points_give_their_span() -> None:
    rng = np.random.default_rng(4)
    direction = np.array([math.cos(0.7), math.sin(0.7)])
    offsets = rng.permutation(np.array([0.0, 0.3, 1.1, 2.5, 4.0]))
    points = np.array([2.0, -1.0]) + offsets[:, None] * direction
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(4.0, rel=1e-12)
    assert len(tree.steiner_points) == 0
    _assert_valid_tree(points, tree)


def test_duplicated_vertex_gives_the_triangle() -> None:
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.4, 0.8]])
    points = np.vstack([triangle, triangle[1], triangle[1]])
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(steiner_length(triangle), rel=1e-12)
    _assert_valid_tree(points, tree)


def test_degenerate_sizes() -> None:
    for points in (np.zeros((0, 2)), np.array([[3.0, 4.0]]), np.array([[1.0, 1.0]] * 4)):
        tree = steiner_tree(points)
        assert tree.length == 0.0
        assert tree.steiner_points.shape == (0, 2)
        _assert_valid_tree(points, tree)
    pair = np.array([[0.0, 0.0], [3.0, 4.0]])
    tree = steiner_tree(pair)
    assert tree.length == pytest.approx(5.0)
    assert sorted(tree.edges[0]) == [0, 1]
    assert steiner_length([]) == 0.0
    assert mst_length(pair) == pytest.approx(5.0)


def test_terminal_of_degree_three() -> None:
    """Equilateral triangle plus its centre: the three spokes (sqrt(3)), no Steiner point."""
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, SQRT3 / 2.0]])
    points = np.vstack([triangle, triangle.mean(axis=0)])
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(SQRT3, rel=1e-12)
    assert len(tree.steiner_points) == 0
    _assert_valid_tree(points, tree)


def test_terminal_of_degree_two() -> None:
    """A terminal halfway along a spoke of the triangle's tree changes nothing."""
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, SQRT3 / 2.0]])
    centre = triangle.mean(axis=0)
    points = np.vstack([triangle, 0.5 * (centre + triangle[2])])
    tree = steiner_tree(points)
    assert tree.length == pytest.approx(SQRT3, rel=1e-12)
    np.testing.assert_allclose(tree.steiner_points, [centre], atol=1e-12)
    _assert_valid_tree(points, tree)


@pytest.mark.parametrize(("n", "cases"), [(3, 80), (4, 80), (5, 60), (6, 40), (7, 25), (8, 15)])
def test_random_sets_obey_the_steiner_ratio_bounds(n: int, cases: int) -> None:
    rng = np.random.default_rng(100 + n)
    for _ in range(cases):
        points = rng.uniform(-50.0, 50.0, size=(n, 2))
        tree = steiner_tree(points)
        mst = mst_length(points)
        assert SQRT3 / 2.0 * mst <= tree.length <= mst + 1e-9
        _assert_valid_tree(points, tree)


def test_clustered_and_lattice_sets_are_valid_trees() -> None:
    rng = np.random.default_rng(9)
    lattice = np.array([[i, j] for i in range(3) for j in range(2)], dtype=float)
    flat = rng.normal(size=(7, 2)) * [1.0, 0.01]
    rounded = np.round(rng.random((7, 2)) * 3)  # with duplicates
    for points in (lattice, flat, rounded):
        tree = steiner_tree(points)
        assert tree.length <= mst_length(points) + 1e-9
        _assert_valid_tree(points, tree)


def test_invariance_under_similarity_and_permutation() -> None:
    rng = np.random.default_rng(5)
    for _ in range(10):
        points = rng.random((6, 2))
        length = steiner_length(points)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        rotation = np.array(
            [[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]]
        )
        moved = points @ rotation.T + rng.uniform(-1e3, 1e3, size=2)
        assert steiner_length(moved) == pytest.approx(length, rel=1e-9)
        assert steiner_length(3.7 * points) == pytest.approx(3.7 * length, rel=1e-9)
        assert steiner_length(rng.permutation(points)) == pytest.approx(length, rel=1e-9)


@pytest.mark.parametrize("n", [4, 5])
def test_random_sets_match_brute_force(n: int) -> None:
    rng = np.random.default_rng(20 + n)
    for _ in range(6):
        points = rng.random((n, 2))
        length = steiner_length(points)
        brute = _brute_force(points)
        assert length <= brute + 1e-9  # the solver is never beaten ...
        assert brute <= length + 1e-5  # ... and the brute force (converging slowly) gets close


def test_mst_length() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert mst_length(square) == pytest.approx(3.0)
    assert mst_length(np.array([[0.0, 0.0], [5.0, 0.0], [2.0, 0.0]])) == pytest.approx(5.0)
    assert mst_length(np.zeros((1, 2))) == 0.0


def test_bad_inputs_are_errors() -> None:
    points = np.random.default_rng(0).random((MAX_TERMINALS + 1, 2))
    with pytest.raises(ValueError, match="at most"):
        steiner_tree(points)
    with pytest.raises(ValueError, match="finite"):
        steiner_tree(np.array([[0.0, 0.0], [np.nan, 1.0], [1.0, 0.0]]))
