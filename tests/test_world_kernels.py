"""The world's compiled kernels run alike as plain Python (NUMBA_DISABLE_JIT=1): a small world
with failures, noise, message loss, non-finite and too fast commands gives the same links,
views and states both ways."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np

from swarm_robot.local_view import Broadcast
from swarm_world.scenario import Scenario
from swarm_world.sensing.medium import Medium, _distinct
from swarm_world.sensing.radio import components
from swarm_world.world import World

SCENARIO = Scenario(
    robots=40,
    leaders=3,
    arena=3.0,
    warmup_ticks=5,
    failure_rate=0.5,
    message_loss=0.2,
    bearing_noise=0.05,
    distance_noise=0.05,
    heading_noise=0.05,
    seed=4,
)
TICKS = 30


def record(path: Path) -> None:
    """Run SCENARIO with seeded random commands; save every tick's links, views and states."""
    world, medium = World(SCENARIO), Medium(SCENARIO)
    broadcasts = Broadcast.initial(SCENARIO.robots, SCENARIO.leaders)
    rng = np.random.default_rng(0)
    arrays: dict[str, np.ndarray] = {}
    for tick in range(TICKS):
        sensing = world.sense()
        view = medium.views(sensing, broadcasts, tick)
        count, labels = components(len(sensing.ids), *world.true_links)
        recorded = {
            "receiver": world.true_links[0],
            "sender": world.true_links[1],
            "edge_robot": view.edge_robot,
            "neighbour_id": view.neighbour_id,
            "rel_pos": view.rel_pos,
            "rel_heading": view.rel_heading,
            "heard_rows": view.heard.rows,
            "labels": np.append(labels, count),
            "positions": world.positions,
            "headings": world.headings,
        }
        arrays.update({f"{name}_{tick}": value for name, value in recorded.items()})
        said = broadcasts.take(sensing.ids)
        said.density_raw = rng.uniform(0.0, 5.0, len(sensing.ids))
        broadcasts.put(sensing.ids, said)
        commands = rng.normal(0.0, 0.3, (len(sensing.ids), 2))
        commands[tick % len(commands)] = (np.nan, 0.1)  # zeroed
        commands[(tick + 7) % len(commands)] *= 10.0  # capped at max_speed
        world.step(commands)
    np.savez(path, **arrays)


def test_compiled_and_plain_python_worlds_are_identical(tmp_path):
    compiled, plain = tmp_path / "compiled.npz", tmp_path / "plain.npz"
    record(compiled)
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    subprocess.run([sys.executable, __file__, str(plain)], env=env, check=True, timeout=300)
    a, b = np.load(compiled), np.load(plain)
    assert sorted(a.files) == sorted(b.files)
    assert sum(a[f"receiver_{t}"].size for t in range(TICKS)) > 500  # links were tested
    assert a[f"labels_{TICKS - 1}"].size < SCENARIO.robots + 1  # robots failed
    for name in a.files:
        assert np.array_equal(a[name], b[name]), name


if __name__ == "__main__":
    record(Path(sys.argv[1]))


def test_distinct_heard_rows_as_numpys_unique():
    rng = np.random.default_rng(1)
    for size in (1, 7, 400):
        rows = rng.integers(0, size, 300)
        expected = np.unique(rows, return_index=True, return_inverse=True)
        for got, want in zip(_distinct(rows, size), expected, strict=True):
            assert np.array_equal(got, want)
