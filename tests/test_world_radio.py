"""Radio model: range, line of sight, ordering, relative poses, components."""

import numpy as np
import pytest

from swarm_world.sensing.radio import _abs, _blocked, components, links, relative_poses, wrap_angle

RANGE, RADIUS = 1.2, 0.05


def pairs(positions):
    receiver, sender = links(np.asarray(positions, dtype=float), RANGE, RADIUS)
    return list(zip(receiver.tolist(), sender.tolist(), strict=True))


def brute_force(positions, radio_range, radius):
    """O(n^3) reference: centre distance < range, no third disc within radius of the segment.

    Dense (i, j, k) arrays: u = p_j - p_i, w = p_k - p_i, t = clip(w.u / u.u, 0, 1).
    """
    n = len(positions)
    u = positions[None, :, :] - positions[:, None, :]  # (i, j, 2)
    w = u[:, None, :, :]  # (i, 1, k, 2): p_k - p_i
    uu = np.einsum("ijc,ijc->ij", u, u)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.clip(np.einsum("ikc,ijc->ijk", u, u) / uu[:, :, None], 0.0, 1.0)
    gap = w - t[..., None] * u[:, :, None, :]
    hit = np.sqrt(np.einsum("ijkc,ijkc->ijk", gap, gap)) < radius
    index = np.arange(n)
    hit[:, index, index] = False  # k = j
    hit[index, :, index] = False  # k = i
    ok = (np.sqrt(uu) < radio_range) & ~hit.any(axis=2)
    ok[index, index] = False
    return [(i, j) for i, j in zip(*np.nonzero(ok), strict=True)]


def unpruned(positions, radio_range, radius):
    """Every pair ``i < j``, tested from ``i`` against every other robot with the module's own
    rounded test (``_abs``, ``_blocked``): no grid and no pruning, so that ``links`` must give
    exactly these pairs (both directions), bit for bit."""
    n = len(positions)
    found = []
    for i in range(n):
        others = np.delete(np.arange(n), i)
        dx = positions[others, 0] - positions[i, 0]
        dy = positions[others, 1] - positions[i, 1]
        for e in np.flatnonzero(others > i):
            length = _abs(dx[e], dy[e])
            if length < radio_range and not _blocked(dx, dy, 0, n - 1, e, length, radius):
                found += [(i, int(others[e])), (int(others[e]), i)]
    return sorted(found)


def rows_with_rim_blockers():
    """Collinear rows of robots (blockers on the segments), beside them robots exactly one
    radius from a row (on the rim of its segments) and at the row's ends one radius beyond the
    last robot and one radius short of the candidate reach."""
    row = np.arange(0.0, 3.0, 0.3)
    line = np.column_stack((row, np.zeros_like(row)))
    rim = np.column_stack((row[1:-1] + 0.15, np.full(len(row) - 2, RADIUS)))
    ends = [[row[-1] + RADIUS, 0.0], [-1.2 - RADIUS, 0.0], [-1.2 + 1e-12, 0.0]]
    diagonal = np.arange(6)[:, None] * [0.4, 0.3] + [0.0, 1.0]
    return np.vstack((line, rim, ends, diagonal))


def lattice(side, spacing):
    """A square lattice of ``side`` x ``side`` robots: many pairs exactly aligned."""
    return np.stack(np.meshgrid(np.arange(side), np.arange(side)), -1).reshape(-1, 2) * spacing


def end_caps():
    """Links just short of the range, each with a blocker beyond its far end: within a radius
    of that end on the axis (at the candidate reach of the near end), off the axis, and
    exactly on the rim; trios 10 m apart, at several angles."""
    trios = []
    for k, angle in enumerate(np.linspace(0.0, 2.0 * np.pi, 7)[:-1]):
        axis = np.array([np.cos(angle), np.sin(angle)])
        normal = np.array([-axis[1], axis[0]])
        near, length = np.array([10.0 * k, 0.0]), RANGE - 1e-13
        beyond = [RANGE + RADIUS - 2e-13, 0.0], [length + 0.03, 0.039], [length, RADIUS]
        for along, across in beyond:
            trios.append([near, near + length * axis, near + along * axis + across * normal])
            near = near + [0.0, 10.0]
    return np.vstack(trios)


CONFIGURATIONS = {
    "end-caps": end_caps(),
    "random-dense": np.random.default_rng(7).uniform(0.0, 2.0, (60, 2)),
    "random-sparse": np.random.default_rng(8).uniform(-3.0, 3.0, (60, 2)),
    "rows-and-rims": rows_with_rim_blockers(),
    "square-lattice": lattice(7, 0.4),
    "hex-lattice": np.column_stack(
        (
            (np.arange(49) % 7 + 0.5 * (np.arange(49) // 7 % 2)) * 0.6,
            np.arange(49) // 7 * 0.6 * np.sqrt(3.0) / 2.0,
        )
    ),
    "far-robot": np.vstack((np.random.default_rng(9).uniform(0.0, 3.0, (40, 2)), [[1e6, -1e6]])),
}


@pytest.mark.parametrize("name", CONFIGURATIONS)
def test_pruned_links_equal_the_unpruned_test(name):
    positions = CONFIGURATIONS[name]
    assert pairs(positions) == unpruned(positions, RANGE, RADIUS)


def test_range_is_strict():
    assert pairs([[0, 0], [1.19, 0]]) == [(0, 1), (1, 0)]
    assert pairs([[0, 0], [1.2, 0]]) == []
    assert pairs([[0.3, -0.2], [0.3, 1.0]]) == []


def test_robot_between_blocks_and_robot_beside_does_not():
    assert pairs([[0, 0], [1.0, 0], [0.5, 0]]) == [(0, 2), (1, 2), (2, 0), (2, 1)]
    assert len(pairs([[0, 0], [1.0, 0], [0.5, 0.06]])) == 6
    assert len(pairs([[0, 0], [1.0, 0], [0.5, 0.049]])) == 4


def test_degenerate_inputs():
    for n in (0, 1):
        receiver, sender = links(np.zeros((n, 2)), RANGE, RADIUS)
        assert receiver.dtype == np.int64 and len(receiver) == len(sender) == 0
    with pytest.raises(ValueError):
        links(np.zeros((3, 2)), RANGE, 0.0)


@pytest.mark.parametrize("seed,side", [(0, 1.0), (1, 2.0), (2, 3.0), (3, 4.0), (4, 6.0)])
def test_matches_brute_force(seed, side):
    positions = np.random.default_rng(seed).uniform(0.0, side, (80, 2))
    assert pairs(positions) == brute_force(positions, RANGE, RADIUS)


def test_links_are_symmetric_and_sorted():
    positions = np.random.default_rng(5).uniform(-3.0, 3.0, (200, 2))
    receiver, sender = links(positions, RANGE, RADIUS)
    keys = receiver * 200 + sender
    assert np.all(np.diff(keys) > 0)
    assert set(zip(receiver.tolist(), sender.tolist(), strict=True)) == set(
        zip(sender.tolist(), receiver.tolist(), strict=True)
    )


def test_relative_pose_of_neighbour_ahead():
    positions = np.array([[1.0, 1.0], [1.0, 1.8]])
    headings = np.array([np.pi / 2, -np.pi / 2])
    rel_pos, rel_heading = relative_poses(positions, headings, np.array([0, 1]), np.array([1, 0]))
    np.testing.assert_allclose(rel_pos, [[0.8, 0.0], [0.8, 0.0]], atol=1e-12)
    np.testing.assert_allclose(rel_heading, [np.pi, np.pi])


def test_relative_pose_left_and_known_rotation():
    positions = np.array([[0.0, 0.0], [1.0, 0.0]])
    rel_pos, rel_heading = relative_poses(
        positions, np.array([-np.pi / 2, 0.3]), np.array([0]), np.array([1])
    )
    np.testing.assert_allclose(rel_pos, [[0.0, 1.0]], atol=1e-12)  # facing -y: +x is left
    np.testing.assert_allclose(rel_heading, [0.3 + np.pi / 2])


def test_wrap_angle_range():
    angles = wrap_angle(np.array([-np.pi, np.pi, 3 * np.pi, -3.5 * np.pi, 0.0]))
    np.testing.assert_allclose(angles, [np.pi, np.pi, np.pi, 0.5 * np.pi, 0.0])


def test_components():
    positions = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0], [5.5, 0.0], [20.0, 0.0]])
    count, labels = components(5, *links(positions, RANGE, RADIUS))
    assert count == 3
    assert labels[0] == labels[1] != labels[2] == labels[3] != labels[4]


def test_far_robot_coarsens_the_grid_and_changes_nothing_else():
    positions = np.random.default_rng(6).uniform(0.0, 3.0, (80, 2))
    far = np.vstack((positions, [[1e6, -1e6]]))
    assert pairs(far) == pairs(positions) == brute_force(positions, RANGE, RADIUS)
