"""World: determinism, leaders, sanitising, failures, sensing, and the leader trajectories."""

import logging

import numpy as np
import pytest

from swarm_world.leaders import TRAJECTORIES, FixedDirections, Radial
from swarm_world.scenario import Scenario
from swarm_world.sensing.neighbours import NeighbourTable
from swarm_world.world import World

SPARSE = Scenario(robots=12, leaders=5, arena=60.0, warmup_ticks=10, seed=3)


def rotate(vectors, angles):
    c, s = np.cos(angles), np.sin(angles)
    return np.column_stack(
        (c * vectors[:, 0] - s * vectors[:, 1], s * vectors[:, 0] + c * vectors[:, 1])
    )


def run(scenario, ticks, command_seed=0):
    world = World(scenario)
    rng = np.random.default_rng(command_seed)
    for _ in range(ticks):
        sensing = world.sense()
        world.step(rng.normal(0.0, 0.5, (len(sensing.ids), 2)))
    return world


def test_same_seed_identical_state_after_200_ticks():
    scenario = Scenario(failure_rate=0.05)
    a, b = run(scenario, 200).ground_truth(), run(scenario, 200).ground_truth()
    assert a.tick == b.tick == 200 and np.isclose(a.time, 200 / 60)
    for field in ("ids", "positions", "headings", "velocities"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    c = run(scenario.replace(seed=1), 5).ground_truth()
    assert not np.array_equal(c.positions, a.positions)


def test_ground_truth_is_a_snapshot_that_later_ticks_do_not_change():
    world = run(SPARSE.replace(warmup_ticks=0), 3)
    truth = world.ground_truth()
    kept = [
        getattr(truth, field).copy() for field in ("ids", "positions", "headings", "velocities")
    ]
    with pytest.raises(ValueError, match="read-only"):
        truth.positions[0, 0] = 1.0
    run_on = np.random.default_rng(1)
    for _ in range(3):
        world.sense()
        world.step(run_on.normal(0.0, 0.5, (len(world.ids), 2)))
    for field, before in zip(("ids", "positions", "headings", "velocities"), kept, strict=True):
        assert np.array_equal(getattr(truth, field), before), field
    assert not np.array_equal(world.ground_truth().positions, truth.positions)


def test_initial_placement_and_leader_ids():
    truth = World(Scenario()).ground_truth()
    assert truth.positions.shape == (400, 2) and np.all(np.abs(truth.positions) <= 5.0)
    assert np.all(np.abs(truth.headings) <= np.pi)
    assert np.array_equal(truth.leader_ids, np.arange(5))


def test_sensing_noise_and_loss_do_not_shift_other_streams():
    noisy = SPARSE.replace(
        robots=60,
        arena=6.0,
        bearing_noise=0.1,
        distance_noise=0.1,
        heading_noise=0.1,
        message_loss=0.3,
        neighbour_timeout=0,
    )
    a, b = run(SPARSE.replace(robots=60, arena=6.0), 50), run(noisy, 50)
    assert np.array_equal(a.ground_truth().positions, b.ground_truth().positions)
    clean, lossy = a.sense(), b.sense()
    assert np.array_equal(b.true_links[0], clean.receiver)
    assert 0.5 < len(lossy.receiver) / len(clean.receiver) < 0.9
    remembered = run(noisy.replace(neighbour_timeout=3), 50).sense()
    assert 0.97 < len(remembered.receiver) / len(clean.receiver) <= 1.0


def test_neighbour_table_bridges_lost_messages_for_timeout_ticks():
    table = NeighbourTable(timeout=3)
    keys = np.array([4, 7, 9])
    pose = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5]])
    delivered, age, pos, heading = table.deliver(
        keys, np.array([True, True, False]), pose[:2], np.array([0.1, 0.2]), tick=0
    )
    assert delivered.tolist() == [True, True, False]  # 9 was never heard: not a neighbour
    assert age.tolist() == [0, 0]
    for tick in (1, 2, 3):  # 7 lost for 1-3 ticks: still there, with the pose of tick 0
        moved = pose[:1] + tick
        delivered, age, pos, heading = table.deliver(
            keys[:2], np.array([True, False]), moved, np.array([0.3]), tick
        )
        assert delivered.tolist() == [True, True] and age.tolist() == [0, tick]
        np.testing.assert_array_equal(pos, [moved[0], [0.0, 1.0]])
        np.testing.assert_array_equal(heading, [0.3, 0.2])
    delivered, age, _, _ = table.deliver(
        keys[:2], np.array([True, False]), pose[:1], np.array([0.0]), tick=4
    )
    assert delivered.tolist() == [True, False] and age.tolist() == [0]  # timed out
    delivered, age, pos, _ = table.deliver(
        keys[:2], np.array([False, True]), pose[1:2], np.array([0.0]), tick=5
    )
    assert delivered.tolist() == [True, True] and age.tolist() == [1, 0]
    table.deliver(keys[1:2], np.array([True]), pose[1:2], np.array([0.0]), tick=6)
    delivered, _, _, _ = table.deliver(
        keys[:2], np.array([False, True]), pose[1:2], np.array([0.0]), tick=7
    )
    assert delivered.tolist() == [False, True]  # 4 left range at tick 6: forgotten at once


def test_lost_links_carry_the_pose_last_received_and_time_out():
    scenario = SPARSE.replace(robots=60, arena=6.0, message_loss=0.5, bearing_noise=0.1)
    world = World(scenario)
    rng = np.random.default_rng(0)
    heard: list[dict[tuple[int, int], np.ndarray]] = []
    stale = missing = 0
    for tick in range(40):
        sensing = world.sense()
        ids = sensing.ids
        true = set(zip(*(ids[end].tolist() for end in world.true_links), strict=True))
        pairs = list(zip(ids[sensing.receiver].tolist(), ids[sensing.sender].tolist(), strict=True))
        assert set(pairs) <= true and sensing.age.max(initial=0) <= 3
        heard.append({})
        for pair, age, pos in zip(pairs, sensing.age.tolist(), sensing.rel_pos, strict=True):
            if age == 0:
                heard[tick][pair] = pos
            else:
                np.testing.assert_array_equal(pos, heard[tick - age][pair])
                stale += 1
        missing += len(true) - len(pairs)
        world.step(rng.normal(0.0, 0.5, (len(ids), 2)))
    assert stale > 1000 and missing > 50


def test_leaders_move_radially_at_the_cap_after_warmup():
    world = World(SPARSE)
    start = world.ground_truth().positions[:5]
    for _ in range(SPARSE.warmup_ticks):
        assert np.all(world.sense().leader_command == 0.0)
        world.step(np.zeros((12, 2)))
    begin = world.ground_truth().positions[:5]
    np.testing.assert_array_equal(begin, start)  # zero commands: nobody moved
    previous = begin
    for _ in range(120):
        sensing = world.sense()
        expected = 0.25 * begin / np.hypot(*begin.T)[:, None]
        heading = world.ground_truth().headings[:5]
        np.testing.assert_allclose(rotate(sensing.leader_command[:5], heading), expected)
        assert np.all(sensing.leader_command[5:] == 0.0)
        world.step(np.ones((12, 2)))  # leaders ignore their commands
        now = world.ground_truth().positions[:5]
        step = now - previous
        assert np.all(np.hypot(*step.T) <= 0.25 / 60 * (1 + 1e-9))
        previous = now
    moved = previous - begin
    np.testing.assert_allclose(moved, expected * 119 / 60, rtol=1e-9)  # one tick of delay


def test_non_finite_commands_do_not_reach_physics(caplog, monkeypatch):
    world = World(SPARSE)
    seen = []
    real = world.physics.set_velocities
    monkeypatch.setattr(
        world.physics,
        "set_velocities",
        lambda v, w: (seen.append((v.copy(), w.copy())), real(v, w)),
    )
    commands = np.tile([0.3, 0.0], (12, 1))
    commands[7] = [np.nan, 0.1]
    commands[8] = [np.inf, 0.0]
    with caplog.at_level(logging.WARNING, logger="swarm_world.world"):
        for _ in range(3):
            world.sense()
            world.step(commands)
    assert all(np.isfinite(v).all() and np.isfinite(w).all() for v, w in seen)
    assert np.all(seen[-1][0][7:9] == 0.0) and np.any(seen[-1][0][9:] != 0.0)
    warned = [r.getMessage() for r in caplog.records]
    assert len(warned) == 2 and "robot 7" in warned[0] and "robot 8" in warned[1]


def test_commands_are_capped_and_shape_checked():
    world = World(SPARSE.replace(warmup_ticks=0, speed_noise=0.0))
    for _ in range(60):
        world.step(np.full((12, 2), 50.0))
    speeds = np.hypot(*world.ground_truth().velocities[5:].T)
    assert np.all(speeds <= 1.0 + 1e-9)
    with pytest.raises(ValueError, match="shape"):
        world.step(np.zeros((11, 2)))


def test_failed_robots_leave_the_world():
    world = World(SPARSE.replace(failure_rate=1.0))
    failed = world.step(np.zeros((12, 2)))
    assert np.array_equal(failed, np.arange(5, 12))
    sensing = world.sense()
    assert np.array_equal(sensing.ids, np.arange(5)) and len(world.physics) == 5
    assert np.array_equal(sensing.leader, np.arange(5))
    assert len(world.step(np.zeros((5, 2)))) == 0


def test_sensing_is_consistent_with_ground_truth():
    world = run(Scenario(robots=80, arena=5.0, warmup_ticks=0, seed=2), 30)
    sensing, truth = world.sense(), world.ground_truth()
    np.testing.assert_allclose(
        rotate(sensing.velocity, truth.headings), truth.velocities, atol=1e-12
    )
    assert np.array_equal(sensing.receiver, world.true_links[0])
    r, s = sensing.receiver, sensing.sender
    world_offset = rotate(sensing.rel_pos, truth.headings[r])
    np.testing.assert_allclose(world_offset, truth.positions[s] - truth.positions[r], atol=1e-12)
    assert np.all(np.hypot(*sensing.rel_pos.T) < 1.2)


def test_radial_leader_at_origin_gets_a_direction():
    initial = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, 0.0]])
    v = Radial(3, 0.25).velocity(0, 0.0, initial, initial)
    np.testing.assert_allclose(np.hypot(*v.T), 0.25)
    np.testing.assert_allclose(v[1], [0.15, 0.2])
    assert not np.allclose(v[0], v[2])


def test_fixed_directions_and_registry():
    assert set(TRAJECTORIES) >= {"radial", "fixed_directions"}
    v = FixedDirections(2, 0.2, angles=[0.0, np.pi / 2]).velocity(5, 0.1, None, None)
    np.testing.assert_allclose(v, [[0.2, 0.0], [0.0, 0.2]], atol=1e-12)
    with pytest.raises(ValueError):
        FixedDirections(2, 0.2, angles=[0.0])
    scenario = SPARSE.replace(
        leader_trajectory="fixed_directions", leader_params={"angles": [0.0, 1.0, 2.0, 3.0, -1.0]}
    )
    world = World(scenario.replace(warmup_ticks=0))
    for _ in range(3):
        world.step(np.zeros((12, 2)))
    np.testing.assert_allclose(world.ground_truth().velocities[0], [0.25, 0.0], atol=1e-12)
