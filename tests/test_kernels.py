"""The compiled rules: the same numbers as plain Python, and the building blocks they share.

The rules are numba kernels; with NUMBA_DISABLE_JIT=1 the same source runs as plain Python.
Both evaluate the same IEEE double operations in the same order (numba compiles without
fastmath, so nothing is reassociated or fused) and call the same libm functions, so the
commands and broadcasts must agree bit for bit, not merely to a tolerance.
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_robot.local_view import HOPS_UNKNOWN, Broadcast
from swarm_robot.rules.boundary import square_threshold
from swarm_robot.rules.gabriel import gabriel_kernel
from swarm_robot.rules.neighbourhood import (
    ID_SPAN,
    NO_KEY,
    by_value,
    hop_key,
    next_by_bearing,
    segment_sum,
    segments,
)

REPO = Path(__file__).resolve().parents[1]

TICKS = 130
"""Past the controller's 100 warm-up ticks, so that every force acts."""


def record(out: Path, ticks: int = TICKS) -> None:
    """Run 60 robots, strategy stretch (every mechanism: All's and ours), with failures and
    message loss, for `ticks` ticks and save every tick's broadcast table (its `command` field
    is the command)."""
    scenario, params = load_trial(
        None, strategy="stretch", robots=60, leaders=3, seed=4, failure_rate=0.1, message_loss=0.1
    )
    trial = Trial(scenario, params)
    tables: dict[str, list[np.ndarray]] = {f.name: [] for f in fields(Broadcast)}
    for _ in range(ticks):
        assert trial.step() is None, "the swarm disconnected; the test needs a longer run"
        for name, values in tables.items():
            values.append(getattr(trial.broadcasts, name).copy())
    np.savez(out, **{name: np.stack(values) for name, values in tables.items()})


def test_plain_python_and_compiled_rules_agree_bit_for_bit(tmp_path):
    compiled, plain = tmp_path / "compiled.npz", tmp_path / "plain.npz"
    record(compiled)
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        f"import test_kernels; test_kernels.record(__import__('pathlib').Path({str(plain)!r}))"
    )
    subprocess.run([sys.executable, "-c", code], env=env, check=True, timeout=600)
    a, b = np.load(compiled), np.load(plain)
    assert np.abs(a["command"]).max() > 0.01, "the swarm must move for the test to mean much"
    assert (a["leader_hops"] < np.iinfo(np.int32).max).any()
    assert (a["thickness"] > 0).any() and (a["density"] > 0).any()
    assert (a["demand"] == 1).any() and ((0 < a["demand"]) & (a["demand"] < 1)).any()
    for name in a.files:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name)


def malformed_rows() -> list[bool]:
    """valid_rows of 6 broadcasts, 4 of them malformed: an infinite sum of finite numbers, a
    nan, a negative hop count, a negative thickness in a read-only int64 field."""
    said = Broadcast.initial(6, 2)
    said.leader_velocity[1, :, 0] = 1e308
    said.help[2, 1] = np.nan
    said.leader_hops[3, 0] = -1
    said.thickness = said.thickness.astype(np.int64)
    said.thickness[4] = -2
    said.thickness.flags.writeable = False
    return said.valid_rows().tolist()


def test_plain_python_and_compiled_validity_checks_agree():
    code = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r}); "
        "import test_kernels; print(test_kernels.malformed_rows())"
    )
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    plain = subprocess.run(
        [sys.executable, "-c", code],
        env=env,
        check=True,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert malformed_rows() == [True, False, False, False, False, True]
    assert plain.stdout.strip() == str(malformed_rows())


CACHE_PROBE = """
from dataclasses import replace
import numpy as np
from numba.core.registry import CPUDispatcher
from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_robot import cdr, controller
from swarm_robot.rules import boundary, critical, demand, density, flocking, gabriel
from swarm_robot import local_view, wire
from swarm_robot.rules import leader, neighbourhood, smoothing, tension, thickness
from swarm_robot.params import ControllerParams
from swarm_world import failures, world
from swarm_world.motion import kinematics, physics
from swarm_world.sensing import medium, radio
from swarm_world.sensing.medium import distinct_heard, select

scenario, params = load_trial(None, strategy="all", robots=20, leaders=2, seed=1)
trial = Trial(scenario, params)
for _ in range(3):
    trial.step()
view = replace(trial.medium.views(trial.world.sense(), trial.broadcasts, 0), tick=1000)
ids = np.arange(view.robots)
heard_ids, heard_row, heard = distinct_heard(view)
raw = wire.views_to_raw(ids, view, heard_ids, heard_row, heard)
_, batch = wire.views_from_raw(raw, lambda _: view.own)
commands = wire.commands_to_raw(0, ids, np.zeros((view.robots, 2)), view.own)
wire.commands_from_fields(wire.command_fields(commands), 2)
one = select(view, np.array([3]))
decoded, _ = wire.robot_views_from_raw(wire.robot_views_to_raw(np.array([3]), one), 2)
single = wire.robot_views_batch(decoded, one.own)
command = wire.robot_commands_to_raw(0, np.array([3]), np.zeros((1, 2)), one.own)
wire.robot_commands_from_raw(command, 2)
for v in (view, batch, single):
    controller.step(v, ControllerParams.preset("stretch"))
modules = (boundary, cdr, controller, critical, demand, density, flocking, gabriel, leader,
           local_view, neighbourhood, smoothing, tension, thickness,
           failures, world, kinematics, physics, medium, radio)
kernels = [k for m in modules for k in vars(m).values() if isinstance(k, CPUDispatcher)]
print(len(kernels), sum(sum(k.stats.cache_hits.values()) for k in kernels),
      sum(sum(k.stats.cache_misses.values()) for k in kernels))
"""


def test_a_fresh_process_loads_every_kernel_from_the_cache_for_engine_and_wire_views():
    """After tools/warm_kernels.py (make setup) a new process compiles nothing, neither the
    world's kernels nor the rules', whether its views come from the engine, a LocalViewBatch
    or a single robot's LocalView message."""
    subprocess.run([sys.executable, "tools/warm_kernels.py"], cwd=REPO, check=True, timeout=600)
    probe = subprocess.run(
        [sys.executable, "-c", CACHE_PROBE], capture_output=True, text=True, timeout=600
    )
    assert probe.returncode == 0, probe.stderr
    kernels, hits, misses = (int(word) for word in probe.stdout.split())
    assert kernels >= 15 and hits >= 10
    assert misses == 0


@pytest.mark.parametrize("seed", range(5))
def test_segment_sum_is_numpys_reduceat_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    count = rng.integers(0, 300, 40)
    count[:3] = (0, 1, 9)
    values = rng.normal(size=count.sum()) * 10.0 ** rng.uniform(-8, 8, count.sum())
    start = np.cumsum(count) - count
    ours = np.array([segment_sum(values, s, n) for s, n in zip(start, count, strict=True)])
    has = count > 0
    theirs = np.zeros(count.size)
    theirs[has] = np.add.reduceat(values, start[has])
    np.testing.assert_array_equal(ours, theirs)
    sequential = np.array([sum(values[s : s + n]) for s, n in zip(start, count, strict=True)])
    assert (sequential != theirs).any(), "a plain loop sums in another order"


def test_links_are_ordered_by_bearing_per_robot_ties_by_link_and_nan_last():
    edge_robot = np.array([0, 0, 0, 0, 0, 1, 1, 2])
    bearing = np.array([3.0, np.nan, 1.0, 3.0, 0.5, 2.0, 1.0, 4.0])
    start, count = segments(edge_robot, 4)
    np.testing.assert_array_equal(start, [0, 5, 7, 8])
    np.testing.assert_array_equal(count, [5, 2, 1, 0])
    following = next_by_bearing(bearing, start, count)
    # robot 0 counter-clockwise: 4 (0.5), 2 (1.0), 0 (3.0), 3 (3.0), 1 (nan), back to 4
    np.testing.assert_array_equal(following, [3, 4, 0, 1, 2, 6, 5, 7])


def test_segments_of_robots_without_links_at_the_start_middle_and_end():
    start, count = segments(np.array([1, 1, 3, 3, 3, 4]), 6)
    np.testing.assert_array_equal(start, [0, 0, 2, 2, 5, 6])
    np.testing.assert_array_equal(count, [0, 2, 0, 3, 1, 0])
    start, count = segments(np.zeros(0, np.int64), 2)
    np.testing.assert_array_equal(start, [0, 0])
    np.testing.assert_array_equal(count, [0, 0])


@pytest.mark.parametrize("seed", range(3))
def test_gabriel_kernel_keeps_exactly_the_links_no_other_neighbour_blocks(seed):
    """Robots of 0 to 9 links (four links are tested at a time, so every remainder occurs)
    against the condition written out pair by pair."""
    rng = np.random.default_rng(seed)
    count = np.tile(np.arange(10), 3)
    start = np.cumsum(count) - count
    x, y = rng.uniform(-1.2, 1.2, (2, count.sum()))
    x[start[count > 2]] = y[start[count > 2]] = np.nan  # a broken link blocks nothing
    kept = gabriel_kernel(start, count, x, y)
    for s, n in zip(start, count, strict=True):
        qx, qy = x[s : s + n], y[s : s + n]
        with np.errstate(invalid="ignore"):  # [n, w]: w blocks n
            blocked = (qx * qx + qy * qy)[None, :] < qx[:, None] * qx + qy[:, None] * qy
        np.testing.assert_array_equal(kept[s : s + n], ~blocked.any(axis=1))
    assert 0 < kept.mean() < 1


def test_hop_key_orders_by_hops_then_by_the_smaller_neighbour_id():
    rng = np.random.default_rng(0)
    hops = rng.choice([0, 1, 2, HOPS_UNKNOWN - 1], 400)
    ids = rng.choice([0, 1, 7, ID_SPAN - 1], 400)
    keys = np.array([hop_key(int(h), int(i)) for h, i in zip(hops, ids, strict=True)])
    assert (keys < NO_KEY).all()
    np.testing.assert_array_equal(np.argsort(keys, kind="stable"), np.lexsort((ids, hops)))
    np.testing.assert_array_equal(keys // ID_SPAN, hops)


def test_square_threshold_compares_like_the_root():
    rng = np.random.default_rng(0)
    for limit in [*rng.uniform(0.01, 3.0, 300), 1.2, 0.0, np.inf, np.nan]:
        threshold = square_threshold(limit)
        near = limit * limit if np.isfinite(limit) else 1.0
        squares = [near, 0.0, np.inf, np.nan, threshold]
        for _ in range(3):
            squares += [np.nextafter(squares[-2], 0.0), np.nextafter(squares[-1], np.inf)]
        for square in squares:
            with np.errstate(invalid="ignore"):
                assert (square >= threshold) == (np.sqrt(square) >= limit), (limit, square)


@pytest.mark.parametrize("seed", range(3))
def test_next_by_bearing_is_the_stable_bearing_order_of_each_robot(seed):
    """Robots of 0 to 9 links (four are placed at a time), with equal bearings and nan."""
    rng = np.random.default_rng(seed)
    count = np.tile(np.arange(10), 3)
    start = np.cumsum(count) - count
    bearing = rng.choice([0.0, 1.0, 2.5, np.nan, *rng.uniform(0, 2 * np.pi, 6)], count.sum())
    following = next_by_bearing(bearing, start, count)
    for s, n in zip(start, count, strict=True):
        order = s + np.argsort(np.nan_to_num(bearing[s : s + n], nan=np.inf), kind="stable")
        np.testing.assert_array_equal(following[order], np.roll(order, -1))


def test_by_value_orders_a_permutation_by_bin():
    rng = np.random.default_rng(0)
    values = np.concatenate([rng.uniform(-4.0, 4.0, 500), [np.nan, -np.inf, np.inf, np.pi]])
    order = by_value(values, 3, values.size - 3, -np.pi, np.pi)
    np.testing.assert_array_equal(np.sort(order), np.arange(3, values.size))
    ranked = np.clip(np.nan_to_num(values[order], nan=-np.inf), -np.pi, np.pi)
    assert (np.diff(ranked) > -2 * np.pi / 128).all()
