"""Radio model: range, line of sight, ordering, relative poses, components."""

import numpy as np
import pytest

from swarm_world.sensing.radio import components, links, relative_poses, wrap_angle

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
