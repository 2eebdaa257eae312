"""Strategy stretch: critical-link tension and demand flow on configurations with known answers."""

from __future__ import annotations

import numpy as np
import pytest
from views import build_view, hexagonal_patch

from swarm_robot import controller
from swarm_robot.local_view import Broadcast
from swarm_robot.params import ControllerParams
from swarm_robot.rules.critical import critical_links
from swarm_robot.rules.demand import demand_flow
from swarm_robot.rules.neighbourhood import Neighbourhood

STRETCH = ControllerParams.preset("stretch")
R = STRETCH.radio_range


def critical_of(positions: np.ndarray, broadcasts: Broadcast | None = None, **over):
    p = STRETCH.replace(**over)
    view = build_view(positions, broadcasts=broadcasts)
    nb = Neighbourhood(view)
    return view, nb, critical_links(view, nb, p), p


def test_links_of_a_chain_are_critical_and_a_triangle_closes_them():
    chain = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    view, _, crit, _ = critical_of(chain)
    assert crit.critical.all()
    assert crit.has_critical.all()
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    _, _, crit, _ = critical_of(triangle)
    assert not crit.critical.any()
    assert not crit.tense.any()


def test_tense_link_pulls_with_the_stated_law_and_cap():
    for d in (0.9, 1.0, 1.1, 1.19):
        pair = np.array([[0.0, 0.0], [d, 0.0]])
        _, _, crit, p = critical_of(pair)
        slack = p.critical_slack * R
        expected = min(p.critical_gain * max(d - slack, 0) / (R - d), p.critical_cap)
        np.testing.assert_allclose(crit.force[0], [expected, 0.0], atol=1e-12)
        np.testing.assert_allclose(crit.force[1], [-expected, 0.0], atol=1e-12)
        assert crit.tense[0] == (d > slack)


def test_forces_of_a_straight_chain_cancel_in_the_middle():
    chain = np.array([[0.0, 0.0], [1.1, 0.0], [2.2, 0.0]])
    _, _, crit, _ = critical_of(chain)
    assert crit.tense.all()
    np.testing.assert_allclose(crit.force[1], 0.0, atol=1e-12)
    assert crit.force[0, 0] > 0 > crit.force[2, 0]


def test_a_link_to_a_leader_is_always_critical():
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.8]])
    heard = Broadcast.initial(3, 1)
    heard.leader_hops[1, 0] = 0  # robot 1 says it is leader 0
    view, _, crit, _ = critical_of(triangle, heard)
    to_leader = view.neighbour_id == 1
    assert crit.critical[to_leader].all()
    assert not crit.critical[~to_leader].any()
    assert crit.leader_near[[0, 2]].all() and not crit.leader_near[1]


def test_interior_of_a_lattice_has_no_critical_link():
    patch = hexagonal_patch(3, 0.6)
    _, nb, crit, _ = critical_of(patch)
    centre = np.flatnonzero(np.linalg.norm(patch, axis=1) < 1.0)
    assert not crit.has_critical[centre].any()


def test_demand_is_one_at_a_tense_robot_and_decays_per_hop():
    chain = np.array([[0.0, 0.0], [1.1, 0.0], [1.5, 0.5], [1.5, -0.5], [2.0, 0.0]])
    heard = Broadcast.initial(5, 1)
    heard.demand[:] = [1.0, 0.0, 0.3, 0.0, 0.0]
    view, nb, crit, p = critical_of(chain, heard, demand_chain_decay=0.97)
    demand, pull = demand_flow(view, nb, crit, p)
    assert demand[0] == 1.0 and crit.tense[0]
    assert crit.has_critical[1:].any() and not crit.has_critical[1:].all()
    for robot in range(1, 5):
        heard_max = heard.demand[view.neighbour_id[view.edge_robot == robot]].max()
        decay = p.demand_chain_decay if crit.has_critical[robot] else p.demand_decay
        expected = 1.0 if crit.tense[robot] else decay * heard_max
        assert demand[robot] == pytest.approx(expected)
    free = ~crit.has_critical & ~crit.leader_near
    assert not free[0] and not (pull[~free] != 0).any()


def test_a_free_robot_moves_toward_its_neediest_neighbour():
    patch = hexagonal_patch(2, 0.6)
    heard = Broadcast.initial(len(patch), 1)
    neighbour = 1  # on the first ring, 0.6 m from the centre
    heard.demand[neighbour] = 0.5
    view, nb, crit, p = critical_of(patch, heard)
    demand, pull = demand_flow(view, nb, crit, p)
    assert not crit.has_critical[0]
    assert demand[0] == pytest.approx(p.demand_decay * 0.5)
    toward = patch[neighbour] / np.linalg.norm(patch[neighbour])
    np.testing.assert_allclose(pull[0], p.weight_demand * demand[0] * toward, atol=1e-12)


def test_stretch_is_all_plus_the_new_mechanisms_and_all_is_unchanged():
    chain = np.array([[0.0, 0.0], [1.1, 0.0], [2.2, 0.1], [2.2, 0.8]])
    view = build_view(chain, np.linspace(-3, 3, len(chain)))
    all_ = controller.step(view, ControllerParams.preset("all"))
    off = controller.step(view, STRETCH.replace(use_critical=False, use_demand=False))
    np.testing.assert_array_equal(all_.command, off.command)
    on = controller.step(view, STRETCH)
    assert not np.allclose(on.command, all_.command)
    assert (on.broadcast.demand > 0).any() and not all_.broadcast.demand.any()
