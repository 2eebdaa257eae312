"""The radio medium: who hears whom, and what they hear.

From the world's sensing of one tick and the last broadcast of every robot, build each live
robot's local view: its odometry, and for each neighbour in range and line of sight the
relative pose and that neighbour's previous broadcast. The headless engine and the ROS 2
world node both deliver exactly these views; a node splits them into its robots' batches.

The broadcast table is copied once per tick (`Medium.views`: so that the views stay what they
were when the table changes), whole, and nothing else: a robot's own last broadcast
(`LocalView.own`) and what each link hears are rows of that copy, gathered per field only when
a rule reads it (`Heard`).

With message loss, a link of age a (its last message arrived a ticks ago, see
`swarm_world.sensing.neighbours`) hears the broadcast its receiver got then: row `sender` of the
broadcast table of a ticks ago, which `Medium` remembers for `neighbour_timeout` ticks.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import fields

import numpy as np
from numba import njit

from swarm_robot.local_view import Broadcast, Heard, LocalView
from swarm_world.scenario import Scenario
from swarm_world.world import Sensing


class Medium:
    """The radio medium of one trial: local views, with the broadcast tables of the last
    `neighbour_timeout` ticks for links heard late (kept only when messages can be lost)."""

    def __init__(self, scenario: Scenario) -> None:
        depth = scenario.neighbour_timeout if scenario.message_loss > 0.0 else 0
        self.past: deque[Broadcast] = deque(maxlen=depth)

    def views(self, sensing: Sensing, broadcasts: Broadcast, tick: int) -> LocalView:
        """`assemble_views` of this tick over a copy of `broadcasts`, which is then remembered
        as one tick old."""
        said = broadcasts.copy()
        view = assemble_views(sensing, said, tick, self.past)
        if self.past.maxlen:
            self.past.appendleft(said)
        return view


def assemble_views(
    sensing: Sensing, broadcasts: Broadcast, tick: int, past: Sequence[Broadcast] = ()
) -> LocalView:
    """The local views of all live robots, rows in `sensing.ids` order.

    broadcasts: one row per robot id (the whole swarm), the last thing each robot said.
    past: the broadcast tables of 1, 2, ... ticks ago, at least as many as the oldest link.
    The views read these tables when a rule reads a field: they must not change meanwhile.
    """
    senders = sensing.ids[sensing.sender]
    heard = Heard(broadcasts, senders)
    if sensing.age.any():
        if sensing.age.max() > len(past):
            raise ValueError(f"links {sensing.age.max()} ticks old, {len(past)} tables kept")
        table = stack([broadcasts, *(past[a] for a in range(sensing.age.max()))])
        heard = Heard(table, sensing.age * len(broadcasts) + senders)
    return LocalView(
        velocity=sensing.velocity,
        omega=sensing.omega,
        leader=sensing.leader,
        leader_command=sensing.leader_command,
        own=Heard(broadcasts, sensing.ids),
        edge_robot=sensing.receiver,
        neighbour_id=senders,
        rel_pos=sensing.rel_pos,
        rel_heading=sensing.rel_heading,
        heard=heard,
        tick=tick,
    )


def stack(tables: Sequence[Broadcast]) -> Broadcast:
    """One Broadcast with the rows of `tables` one after the other."""
    return Broadcast(
        **{f.name: np.concatenate([getattr(t, f.name) for t in tables]) for f in fields(Broadcast)}
    )


def select(view: LocalView, rows: np.ndarray) -> LocalView:
    """The sub-batch of robots `rows` (ascending indices into the view's robots)."""
    renumber = np.full(view.robots, -1)
    renumber[rows] = np.arange(rows.size)
    keep = renumber[view.edge_robot] >= 0
    links = view.only_links(keep)
    return LocalView(
        velocity=view.velocity[rows],
        omega=view.omega[rows],
        leader=view.leader[rows],
        leader_command=view.leader_command[rows],
        own=view.own.take(rows),
        edge_robot=renumber[links.edge_robot],
        neighbour_id=links.neighbour_id,
        rel_pos=links.rel_pos,
        rel_heading=links.rel_heading,
        heard=links.heard,
        tick=view.tick,
    )


def distinct_heard(view: LocalView) -> tuple[np.ndarray, np.ndarray, Broadcast]:
    """The k distinct broadcasts heard in a view of `assemble_views` (one per sender, or more
    when some hear it late): (sender ids (k,), row (E,) of each link among them, the k rows),
    the k rows in ascending order of their row in the broadcast table."""
    rows, first, row = _distinct(view.heard.rows, len(view.heard.table))
    return view.neighbour_id[first], row, view.heard.table.take(rows)


@njit(cache=True)
def _distinct(values: np.ndarray, size: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.unique(values, return_index=True, return_inverse=True)`` for (E,) integers in
    ``0..size-1``, by counting: (k,) distinct values ascending, (k,) the first link of each,
    (E,) the index of each link's value among them."""
    first = np.full(size, -1, np.int64)
    for e in range(len(values)):
        if first[values[e]] < 0:
            first[values[e]] = e
    rank = np.full(size, -1, np.int64)
    k = 0
    for v in range(size):
        if first[v] >= 0:
            rank[v] = k
            k += 1
    distinct, where = np.empty(k, np.int64), np.empty(k, np.int64)
    for v in range(size):
        if rank[v] >= 0:
            distinct[rank[v]], where[rank[v]] = v, first[v]
    inverse = np.empty(len(values), np.int64)
    for e in range(len(values)):
        inverse[e] = rank[values[e]]
    return distinct, where, inverse
