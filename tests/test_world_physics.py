"""Disc physics: contacts, velocity drive, bookkeeping across removals, determinism."""

import numpy as np

from swarm_world.motion.physics import COLLISION_SLOP, DiscPhysics

DT = 1 / 60
RADIUS = 0.05


def test_discs_driven_into_each_other_do_not_pass_through():
    physics = DiscPhysics(np.array([[-0.5, 0.0], [0.5, 0.0]]), np.zeros(2), RADIUS)
    gaps = []
    for _ in range(240):
        physics.set_velocities(np.array([[1.0, 0.0], [-1.0, 0.0]]), np.zeros(2))
        physics.step(DT)
        positions = physics.state()[0]
        gaps.append(np.hypot(*(positions[1] - positions[0])))
    assert min(gaps) > 2 * RADIUS - 2.0 * DT - COLLISION_SLOP  # one step at 2 m/s closing
    assert all(g > 2 * RADIUS - 2e-3 for g in gaps[-120:])  # pushing, settled
    assert positions[0, 0] < 0.0 < positions[1, 0]


def test_crowd_pushed_together_keeps_small_overlaps():
    rng = np.random.default_rng(2)
    physics = DiscPhysics(rng.uniform(-1.5, 1.5, (150, 2)), np.zeros(150), RADIUS)
    for _ in range(300):
        positions = physics.state()[0]
        physics.set_velocities(-np.clip(positions, -0.5, 0.5), np.zeros(150))
        physics.step(DT)
    positions = physics.state()[0]
    gaps = np.hypot(*(positions[:, None] - positions[None]).transpose(2, 0, 1))
    gaps[np.diag_indices(150)] = np.inf
    assert gaps.min() > 2 * RADIUS - 3e-3


def test_free_disc_follows_its_command_one_step_later():
    physics = DiscPhysics(np.zeros((1, 2)), np.array([0.4]), RADIUS)
    physics.set_velocities(np.array([[0.3, -0.6]]), np.array([1.5]))
    for _ in range(11):
        physics.step(DT)
    positions, headings, velocities, omega = physics.state()
    np.testing.assert_allclose(positions[0], np.array([0.3, -0.6]) * 10 * DT, atol=1e-12)
    np.testing.assert_allclose(headings[0], 0.4 + 1.5 * 10 * DT, atol=1e-12)
    np.testing.assert_allclose(velocities[0], [0.3, -0.6], atol=1e-12)
    np.testing.assert_allclose(omega[0], 1.5, atol=1e-12)


def test_state_keeps_creation_order_across_removals():
    rng = np.random.default_rng(0)
    start, headings = rng.uniform(-20, 20, (50, 2)), rng.uniform(-3, 3, 50)
    physics = DiscPhysics(start, headings, RADIUS)
    np.testing.assert_array_equal(physics.state()[0], start)
    np.testing.assert_array_equal(physics.state()[1], headings)
    keep = np.ones(50, dtype=bool)
    for doomed in ([3, 0, 17], [40, 1], [10]):
        live = np.flatnonzero(keep)
        physics.remove(np.array(doomed))
        keep[live[doomed]] = False
    velocity = rng.normal(size=(keep.sum(), 2))
    physics.set_velocities(velocity, np.zeros(keep.sum()))
    physics.step(DT)
    physics.step(DT)
    positions, _, velocities, _ = physics.state()
    assert len(physics) == keep.sum() == 44
    np.testing.assert_allclose(velocities, velocity, atol=1e-12)
    np.testing.assert_allclose(positions, start[keep] + velocity * DT, atol=1e-12)


def test_deterministic():
    def run():
        rng = np.random.default_rng(4)
        physics = DiscPhysics(rng.uniform(-1, 1, (80, 2)), np.zeros(80), RADIUS)
        for _ in range(100):
            physics.set_velocities(rng.normal(size=(80, 2)), rng.normal(size=80))
            physics.step(DT)
        return physics.state()

    for a, b in zip(run(), run(), strict=True):
        np.testing.assert_array_equal(a, b)


def test_state_is_read_only_and_not_changed_by_later_steps():
    physics = DiscPhysics(np.array([[0.0, 0.0], [1.0, 0.0]]), np.zeros(2), RADIUS)
    physics.set_velocities(np.array([[0.5, 0.0], [0.0, 0.5]]), np.array([1.0, -1.0]))
    physics.step(DT)
    state = physics.state()
    kept = [value.copy() for value in state]
    assert not any(value.flags.writeable for value in state)
    physics.step(DT)
    for value, before in zip(state, kept, strict=True):
        np.testing.assert_array_equal(value, before)
    assert not np.array_equal(physics.state()[0], state[0])
