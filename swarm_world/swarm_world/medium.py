"""The radio medium: who hears whom, and what they hear.

From the world's sensing of one tick and the last broadcast of every robot, build each live
robot's local view: its odometry, and for each neighbour in range and line of sight the
relative pose and that neighbour's previous broadcast. The headless engine and the ROS 2
world node both deliver exactly these views; a node splits them into its robots' batches.

The live robots' broadcasts are copied once per tick (`LocalView.own`); every link hears its
sender's row of that copy, gathered per field only when a rule reads it (`Heard`).
"""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import Broadcast, Heard, LocalView
from swarm_world.world import Sensing


def assemble_views(sensing: Sensing, broadcasts: Broadcast, tick: int) -> LocalView:
    """The local views of all live robots, rows in `sensing.ids` order.

    broadcasts: one row per robot id (the whole swarm), the last thing each robot said.
    """
    ids = sensing.ids
    own = broadcasts.take(ids)
    return LocalView(
        velocity=sensing.velocity,
        omega=sensing.omega,
        leader=sensing.leader,
        leader_command=sensing.leader_command,
        own=own,
        edge_robot=sensing.receiver,
        neighbour_id=ids[sensing.sender],
        rel_pos=sensing.rel_pos,
        rel_heading=sensing.rel_heading,
        heard=Heard(own, sensing.sender),
        tick=tick,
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


def distinct_senders(view: LocalView) -> tuple[np.ndarray, np.ndarray]:
    """(sender ids (k,) ascending, row (E,) of each link's sender among them)."""
    senders, row = np.unique(view.neighbour_id, return_inverse=True)
    return senders, row
