"""Where a swarm broke: diagnostics on constructed configurations with known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_eval.scoring.diagnostics import breakage, graph_tree_length
from swarm_eval.scoring.evaluation import Evaluator
from swarm_world.sensing.radio import components, links

R = 1.2


def test_tree_of_a_straight_chain_is_its_length():
    chain = np.column_stack((np.arange(11) * 1.0, np.zeros(11)))
    receiver, sender = links(chain, R, 0.05)
    assert graph_tree_length(chain, receiver, sender, np.array([0, 10])) == pytest.approx(10.0)


def test_tree_of_a_star_is_the_sum_of_its_arms():
    arms = [
        np.column_stack((np.arange(1, 6) * c, np.arange(1, 6) * s))
        for c, s in ((1.0, 0.0), (-0.5, math.sqrt(3) / 2), (-0.5, -math.sqrt(3) / 2))
    ]
    star = np.concatenate([np.zeros((1, 2)), *arms])
    receiver, sender = links(star, R, 0.05)
    tips = np.array([5, 10, 15])
    assert graph_tree_length(star, receiver, sender, tips) == pytest.approx(15.0)


def test_a_broken_chain_names_the_detached_part_and_its_gap():
    chain = np.column_stack((np.r_[np.arange(8) * 1.0, 7.0 + 1.5 + np.arange(3)], np.zeros(11)))
    receiver, sender = links(chain, R, 0.05)
    count, labels = components(len(chain), receiver, sender)
    assert count == 2
    leaders = np.array([0, 10])
    broke = breakage(chain, labels, leaders, receiver, R, 12.5)
    assert broke.detached_robots == 3 and broke.detached_leaders == 1
    assert broke.gap_m == pytest.approx(1.5)
    assert broke.gap_leader_m == pytest.approx(10.5 - 7.75)
    assert broke.gap_robots == 2  # the gap's two ends, 0.75 m from its middle
    assert broke.thin_share == 1.0
    assert broke.tree_length == 12.5


def test_the_evaluator_reports_where_a_chain_broke_and_its_last_tree():
    chain = np.column_stack((np.arange(10) * 1.0, np.zeros(10)))
    ids, leaders = np.arange(10), np.array([0, 9])
    ev = Evaluator(10, R, 0.05)
    assert ev.observe(1, 0.1, ids, chain, leaders) is None
    broken = chain.copy()
    broken[6:, 0] += 0.5
    out = ev.observe(2, 0.2, ids, broken, leaders)
    assert out.disconnected and out.breakage.detached_robots == 4
    assert out.breakage.gap_m == pytest.approx(1.5)
    assert out.breakage.tree_length == pytest.approx(9.0)
