"""Batch independence: a robot decides bit for bit the same in any batch that contains it.

The headless engine calls the controller once with every live robot, the ROS 2 robot processes
call it with their own robots (or one robot at a time); both must give identical runs. The view
is a realistic one: the headless engine after a few hundred ticks, with a few malformed
broadcasts in it.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_robot import controller
from swarm_robot.controller import Decision
from swarm_robot.local_view import Broadcast, LocalView
from swarm_robot.params import ControllerParams
from swarm_world.sensing.medium import assemble_views, select


@pytest.fixture(scope="module", params=["all", "stretch"])
def swarm(request) -> tuple[LocalView, ControllerParams, Decision]:
    """The views of all 200 robots at tick 300 of a trial (strategies all and stretch, which
    has the most mechanisms), and their decision."""
    scenario, params = load_trial(
        None, strategy=request.param, robots=200, leaders=5, max_time=10.0
    )
    trial = Trial(scenario, params)
    for _ in range(300):
        assert trial.step() is None
    broadcasts = trial.broadcasts.copy()
    broadcasts.boundary_angle[[11, 57]] = np.nan
    broadcasts.thickness[120] = -3
    view = assemble_views(trial.world.sense(), broadcasts, trial.tick)
    return view, params, controller.step(view, params)


def assert_rows_equal(whole: Decision, rows: np.ndarray, part: Decision) -> None:
    """The decision of a sub-batch equals rows `rows` of the whole batch's, exactly (a robot
    whose own memory is corrupt keeps a nan where the whole batch has it)."""
    assert np.array_equal(whole.command[rows], part.command)
    assert np.array_equal(whole.ignored[rows], part.ignored)
    for f in fields(Broadcast):
        expected, got = getattr(whole.broadcast, f.name)[rows], getattr(part.broadcast, f.name)
        assert np.array_equal(expected, got, equal_nan=expected.dtype.kind == "f"), f.name


def test_the_view_is_realistic(swarm):
    view, params, whole = swarm
    assert view.links > 10 * view.robots
    assert whole.broadcast.large_boundary.any() and not whole.broadcast.large_boundary.all()
    assert (whole.broadcast.thickness > 1).any()
    assert (whole.broadcast.leader_hops < 10).all()
    assert 0 < whole.ignored.sum() < view.links
    if params.use_demand:
        assert 0 < (whole.broadcast.demand == 1).sum() < view.robots
        assert (0 < whole.broadcast.demand).sum() > (whole.broadcast.demand == 1).sum()


@pytest.mark.parametrize("seed", range(6))
def test_random_sub_batches_decide_as_the_whole_swarm(swarm, seed):
    view, params, whole = swarm
    rng = np.random.default_rng(seed)
    size = [1, 7, 40, 100, 150, 199][seed]
    rows = np.sort(rng.choice(view.robots, size, replace=False))
    assert_rows_equal(whole, rows, controller.step(select(view, rows), params))


def test_a_partition_into_processes_decides_as_the_whole_swarm(swarm):
    view, params, whole = swarm
    process = np.random.default_rng(9).integers(0, 3, view.robots)
    for k in range(3):
        rows = np.flatnonzero(process == k)
        assert_rows_equal(whole, rows, controller.step(select(view, rows), params))


def test_robots_alone_decide_as_in_the_whole_swarm(swarm):
    view, params, whole = swarm
    for robot in np.random.default_rng(3).choice(view.robots, 12, replace=False):
        rows = np.array([robot])
        assert_rows_equal(whole, rows, controller.step(select(view, rows), params))


def test_lazily_gathered_broadcasts_decide_as_copied_ones(swarm):
    view, params, whole = swarm
    copied = replace(view, heard=view.heard.copy())
    assert type(copied.heard) is Broadcast
    assert_rows_equal(whole, np.arange(view.robots), controller.step(copied, params))
