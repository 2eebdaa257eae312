"""The controller's mechanisms on constructed configurations whose answer is known."""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest
from views import build_view, hexagonal_patch, lattice_strip

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_robot import controller
from swarm_robot.local_view import HOPS_UNKNOWN, Broadcast
from swarm_robot.params import ControllerParams
from swarm_robot.rules import boundary, density, leader
from swarm_robot.rules.gabriel import gabriel_links
from swarm_robot.rules.neighbourhood import Neighbourhood
from swarm_robot.schema import ConfigError

ALL = ControllerParams.preset("all")


def settle(
    positions: np.ndarray,
    ticks: int,
    leaders: int = 1,
    leader_ids=None,
    headings=None,
    params: ControllerParams = ALL,
):
    """Run the rules on a static configuration so public variables propagate; last decision."""
    rng = np.random.default_rng(1)
    headings = rng.uniform(-np.pi, np.pi, len(positions)) if headings is None else headings
    broadcasts = Broadcast.initial(len(positions), leaders)
    for _ in range(ticks):
        view = build_view(
            positions, headings, broadcasts=broadcasts, leaders=leaders, leader_ids=leader_ids
        )
        decision = controller.step(view, params)
        broadcasts = decision.broadcast
    return decision, view


def test_boundary_of_hexagonal_patch_is_its_rim():
    rings = 4
    positions = hexagonal_patch(rings, 0.6)
    decision, _ = settle(positions, 1)
    rim = np.arange(len(positions)) >= 1 + 3 * rings * (rings - 1)
    np.testing.assert_array_equal(decision.broadcast.boundary, rim)


def test_large_hole_is_boundary_and_small_hole_is_ignored():
    positions = hexagonal_patch(12, 0.6)
    radius = np.linalg.norm(positions, axis=1)
    with_big_hole = positions[radius > 3.5]
    decision, _ = settle(with_big_hole, 200)
    b = decision.broadcast
    rim_of_hole = (np.linalg.norm(with_big_hole, axis=1) < 4.1) & b.boundary
    assert rim_of_hole.sum() > 30
    assert b.large_boundary[rim_of_hole].all()

    positions = hexagonal_patch(6, 0.6)
    radius = np.linalg.norm(positions, axis=1)
    with_small_hole = positions[radius > 0.7]
    decision, _ = settle(with_small_hole, 200)
    b = decision.broadcast
    rim_of_hole = (np.linalg.norm(with_small_hole, axis=1) < 1.3) & b.boundary
    assert rim_of_hole.sum() >= 6
    assert not b.large_boundary[rim_of_hole].any()
    outer = np.linalg.norm(with_small_hole, axis=1) > 3.1
    assert b.large_boundary[outer].all()


def test_hop_counts_on_a_chain():
    positions = np.column_stack((np.arange(8) * 1.0, np.zeros(8)))
    decision, _ = settle(
        positions, 10, leaders=2, leader_ids={0: 0, 7: 1}, params=ControllerParams.preset("leader")
    )
    hops = decision.broadcast.leader_hops
    np.testing.assert_array_equal(hops[:, 0], np.arange(8))
    np.testing.assert_array_equal(hops[:, 1], np.arange(8)[::-1])


def test_unreachable_leader_stays_unknown():
    positions = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]])
    decision, _ = settle(positions, 5, leaders=1, leader_ids={2: 0})
    np.testing.assert_array_equal(decision.broadcast.leader_hops[:, 0], [HOPS_UNKNOWN] * 2 + [0])


def test_leader_direction_points_to_the_leader_in_each_frame():
    positions = np.column_stack((np.arange(6) * 1.0, np.zeros(6)))
    headings = np.random.default_rng(3).uniform(-np.pi, np.pi, 6)
    decision, _ = settle(positions, 10, leader_ids={0: 0}, headings=headings)
    direction = decision.broadcast.leader_direction[1:, 0]
    world = np.stack(
        (
            np.cos(headings[1:]) * direction[:, 0] - np.sin(headings[1:]) * direction[:, 1],
            np.sin(headings[1:]) * direction[:, 0] + np.cos(headings[1:]) * direction[:, 1],
        ),
        axis=1,
    )
    np.testing.assert_allclose(world, np.tile([-1.0, 0.0], (5, 1)), atol=1e-12)


def test_combination_weights_follow_inverse_hop_distance():
    hops = np.array([[1, 3, HOPS_UNKNOWN]], np.int32)
    weights = leader.combination_weights(hops, ALL)
    np.testing.assert_allclose(weights, [[0.75, 0.25, 0.0]])


def test_gabriel_neighbourhood_of_a_square_with_centre():
    side = 0.8
    square = np.array([[0, 0], [side, 0], [side, side], [0, side], [side / 2, side / 2]])
    view = build_view(square)
    kept = gabriel_links(view, Neighbourhood(view))
    links = zip(view.edge_robot[kept], view.neighbour_id[kept], strict=True)
    pairs = {(int(r), int(s)) for r, s in links}
    sides = {(0, 1), (1, 2), (2, 3), (3, 0)}
    spokes = {(k, 4) for k in range(4)}
    expected = sides | {(b, a) for a, b in sides} | spokes | {(b, a) for a, b in spokes}
    assert pairs == expected


@pytest.mark.parametrize("rows", [3, 5, 7])
def test_boundary_distance_and_thickness_on_a_strip(rows):
    positions = lattice_strip(rows, 40, 0.6)
    decision, _ = settle(positions, 60)
    b = decision.broadcast
    row = np.repeat(np.arange(rows), 40)
    middle = (positions[:, 0] > 4) & (positions[:, 0] < 19)
    expected_b = np.minimum(row, rows - 1 - row)
    np.testing.assert_array_equal(b.boundary_hops[middle], expected_b[middle])
    np.testing.assert_array_equal(b.thickness[middle], (rows - 1) // 2)
    centre = middle & (expected_b == (rows - 1) // 2)
    np.testing.assert_array_equal(b.centre_hops[centre], 0)
    np.testing.assert_array_equal(b.centre_hops[middle], ((rows - 1) // 2 - expected_b)[middle])


def test_density_force_attracts_to_sparse_and_repels_from_crowded():
    positions = np.array([[0.0, 0.0], [0.5, 0.0]])
    broadcasts = Broadcast.initial(2, 1)
    view = build_view(positions, broadcasts=broadcasts)
    nb = Neighbourhood(view)
    view.heard.density[:] = ALL.density_target - 1.0
    assert density.density_force(view, nb, ALL)[0, 0] > 0
    view.heard.density[:] = ALL.density_target + 1.0
    assert density.density_force(view, nb, ALL)[0, 0] < 0
    view.heard.density[:] = ALL.density_target
    assert density.density_force(view, nb, ALL)[0, 0] == 0


def test_density_of_lattice_interior_counts_neighbours_over_disc():
    positions = hexagonal_patch(5, 0.6)
    view = build_view(positions * 1.0001)
    nb = Neighbourhood(view)
    state = boundary.detect(view, nb, ALL)
    raw = density.raw_density(nb, state, ALL)
    assert raw[0] == pytest.approx(12 / (np.pi * 1.2**2))


def test_tension_pulls_a_corner_robot_inward():
    positions = hexagonal_patch(3, 0.6)
    decision, view = settle(positions, 1, params=ControllerParams.preset("base"))
    nb = Neighbourhood(view)
    state = boundary.detect(view, nb, ALL)
    from swarm_robot.rules.tension import tension_force

    force = tension_force(view, state)
    corner = int(np.argmax(np.linalg.norm(positions, axis=1)))
    outward = positions[corner] / np.linalg.norm(positions[corner])
    heading = view_heading(view, corner, positions)
    world_force = np.array(
        [
            np.cos(heading) * force[corner, 0] - np.sin(heading) * force[corner, 1],
            np.sin(heading) * force[corner, 0] + np.cos(heading) * force[corner, 1],
        ]
    )
    assert np.dot(world_force, outward) < -0.1
    interior = np.linalg.norm(positions, axis=1) < 1.0
    assert np.all(force[interior] == 0)


def view_heading(view, robot: int, positions: np.ndarray) -> float:
    """The heading of `robot`, recovered from one neighbour's world and body-frame offsets."""
    link = int(np.nonzero(view.edge_robot == robot)[0][0])
    world = positions[view.neighbour_id[link]] - positions[robot]
    body = view.rel_pos[link]
    return float(np.arctan2(world[1], world[0]) - np.arctan2(body[1], body[0]))


def test_malformed_broadcasts_are_ignored_and_counted():
    positions = hexagonal_patch(2, 0.6)
    broadcasts = Broadcast.initial(len(positions), 1)
    broadcasts.velocity[3] = np.nan
    broadcasts.leader_hops[5] = -7
    view = build_view(positions, broadcasts=broadcasts)
    decision = controller.step(view, ALL)
    assert np.isfinite(decision.command).all()
    heard_bad = np.isin(view.neighbour_id, [3, 5])
    np.testing.assert_array_equal(
        decision.ignored, np.bincount(view.edge_robot[heard_bad], minlength=len(positions))
    )
    assert decision.ignored.sum() > 0


def scrambled(n: int, leaders: int, seed: int) -> Broadcast:
    """n broadcasts of small random numbers in every field, in the fields' dtypes."""
    rng = np.random.default_rng(seed)
    initial = Broadcast.initial(n, leaders)
    return Broadcast(
        **{
            f.name: rng.integers(0, 9, getattr(initial, f.name).shape).astype(
                getattr(initial, f.name).dtype
            )
            for f in fields(Broadcast)
        }
    )


@pytest.mark.parametrize(
    "rows", [[2, 3, 4], [5, 0, 6], [-3, -2, -1], np.isin(np.arange(8), [1, 4, 7])]
)
def test_put_and_take_move_the_rows_numpy_indexing_moves(rows):
    table, other = scrambled(8, 2, seed=1), scrambled(3, 2, seed=2)
    ours = table.copy()
    ours.put(rows, other)
    taken = table.take(rows)
    for f in fields(Broadcast):
        expected = getattr(table, f.name).copy()
        expected[rows] = getattr(other, f.name)
        np.testing.assert_array_equal(getattr(ours, f.name), expected, err_msg=f.name)
        np.testing.assert_array_equal(
            getattr(taken, f.name), getattr(table, f.name)[rows], err_msg=f.name
        )
    with pytest.raises(IndexError):
        table.put([6, 7, 8], other)


def test_views_read_own_and_heard_rows_of_one_copy_of_the_table_made_as_they_were_made():
    scenario, params = load_trial(None, strategy="all", robots=30, leaders=2, seed=2)
    trial = Trial(scenario, params)
    for _ in range(5):
        trial.step()
    trial.world.remove(np.array([4, 9]))
    sensing = trial.world.sense()
    view = trial.medium.views(sensing, trial.broadcasts, trial.tick)
    assert view.own.table is view.heard.table and view.own.table is not trial.broadcasts
    own = trial.broadcasts.take(sensing.ids)
    heard = trial.broadcasts.take(sensing.ids[sensing.sender])
    trial.broadcasts.put(sensing.ids, Broadcast.initial(sensing.ids.size, 2))
    for f in fields(Broadcast):
        np.testing.assert_array_equal(getattr(view.own, f.name), getattr(own, f.name))
        np.testing.assert_array_equal(getattr(view.heard, f.name), getattr(heard, f.name))


def test_valid_rows_need_finite_sums_and_nonnegative_integers_in_any_layout():
    said = Broadcast.initial(5, 2)
    said.leader_velocity[1, :, 0] = 1e308  # every number finite, their sum is not
    said.help[2, 1] = np.nan
    said.thickness[3] = -1
    expected = [True, False, False, False, True]
    np.testing.assert_array_equal(said.valid_rows(), expected)
    decoded = {f.name: getattr(said, f.name).copy() for f in fields(Broadcast)}
    decoded["thickness"] = decoded["thickness"].astype(np.int64)
    decoded["density"] = np.repeat(decoded["density"], 2)[::2]
    for value in decoded.values():
        value.flags.writeable = False
    np.testing.assert_array_equal(Broadcast(**decoded).valid_rows(), expected)


def test_a_strategy_broadcasts_the_initial_values_of_the_fields_it_does_not_compute():
    decision, _ = settle(
        hexagonal_patch(2, 0.6), 3, leaders=2, params=ControllerParams.preset("base")
    )
    initial = Broadcast.initial(len(decision.command), 2)
    computed = {"velocity", "command", "boundary", "boundary_angle", "large_boundary"}
    for f in fields(Broadcast):
        if f.name not in computed:
            np.testing.assert_array_equal(
                getattr(decision.broadcast, f.name), getattr(initial, f.name), err_msg=f.name
            )
    assert decision.broadcast.boundary.any() and not decision.broadcast.boundary.all()
    with pytest.raises(TypeError):
        Broadcast.initial(2, 1, speed=np.zeros(2))


def test_a_robot_alone_decides_without_neighbours():
    view = build_view(np.zeros((1, 2)), leaders=2)
    decision = controller.step(view, ALL)
    assert decision.broadcast.boundary[0]
    np.testing.assert_array_equal(decision.broadcast.leader_hops, [[HOPS_UNKNOWN] * 2])
    assert np.isfinite(decision.command).all()


def test_command_smoothing_blends_the_last_command_turned_into_the_new_frame():
    view = build_view(hexagonal_patch(2, 0.6))
    own = view.own.copy()
    own.command[:] = [0.3, 0.0]
    view = replace(view, own=own, omega=np.full(view.robots, 6.0))  # 0.1 rad per tick
    loose = ALL.replace(max_speed=100.0, command_smoothing=0.0)
    raw = controller.step(view, loose)
    assert np.array_equal(raw.broadcast.command, raw.command)
    smooth = controller.step(view, loose.replace(command_smoothing=0.75))
    last = 0.3 * np.array([np.cos(-0.1), np.sin(-0.1)])
    np.testing.assert_allclose(smooth.command, 0.75 * last + 0.25 * raw.command, atol=1e-12)
    assert np.array_equal(smooth.broadcast.command, smooth.command)
    with pytest.raises(ConfigError, match="command_smoothing"):
        ALL.replace(command_smoothing=1.0)


def jitter_under_noise(smoothing: float) -> float:
    """Std of the tick-to-tick change of the commands on a static patch sensed with 5%
    bearing and distance noise."""
    positions = hexagonal_patch(3, 0.6)
    params = ALL.replace(command_smoothing=smoothing)
    rng = np.random.default_rng(2)
    broadcasts = Broadcast.initial(len(positions), 1)
    commands = []
    for _ in range(300):
        view = build_view(positions, broadcasts=broadcasts)
        bearing = rng.normal(0.0, 0.05, view.links)
        scale = 1.0 + rng.normal(0.0, 0.05, view.links)[:, None]
        c, s = np.cos(bearing), np.sin(bearing)
        x, y = view.rel_pos[:, 0], view.rel_pos[:, 1]
        noisy = np.column_stack((c * x - s * y, s * x + c * y)) * scale
        decision = controller.step(replace(view, rel_pos=noisy), params)
        broadcasts = decision.broadcast
        commands.append(decision.command)
    return float(np.diff(np.array(commands[100:]), axis=0).std())


def test_command_smoothing_damps_the_jitter_of_noisy_sensing():
    raw, smooth = jitter_under_noise(0.0), jitter_under_noise(0.8)
    assert raw > 0.0 and smooth < 0.5 * raw
