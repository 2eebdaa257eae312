"""Per-robot mode: one rclpy node per robot, and the batch in which their rules run.

Each `RobotNode` has its own topics, /robot_<id>/local_view in and /robot_<id>/command out.
Its view joins the process's `PendingViews`, which decides the views of one tick in one call
of the batched rules as soon as every robot that had a view last tick has one again (or the
executor found nothing more to deliver, `flush`). The rules are row-independent
(tests/test_batching.py), so every robot still decides on its own view alone, bit for bit as
if it had decided by itself, while the per-tick cost is that of one batch. A view that is
not one, or of a tick its robot answered already (a copy, a replay, a flood), is dropped
before it is decoded, through the process's `drops.Drops`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from builtin_interfaces.msg import Time
from rclpy.node import Node
from rclpy.parameter import Parameter

from swarm_msgs.msg import RobotCommand
from swarm_robot import controller, topics, wire
from swarm_robot.drops import Drops, Freshness
from swarm_robot.local_view import Broadcast, LocalView

Decide = Callable[[np.ndarray, LocalView], controller.Decision]
"""Decide(ids, view): the decision of robots `ids` on their views, remembering what they say."""


class RobotNode(Node):
    """One robot: /robot_<id>/local_view in, /robot_<id>/command out (serialized messages,
    `wire.robot_views_from_raw`).

    The node keeps no parameter services and no /clock subscription (it takes its stamps from
    the views): with hundreds of nodes in a process these would outnumber the robot's own
    topics and their traffic."""

    def __init__(self, robot: int, pending: PendingViews) -> None:
        super().__init__(
            f"robot_{robot}",
            start_parameter_services=False,
            parameter_overrides=[Parameter("use_sim_time", value=False)],
        )
        self.robot = robot
        self.topic = topics.robot_views(robot)
        self.freshness = Freshness()
        self.command = self.create_publisher(
            RobotCommand, topics.robot_command(robot), topics.STREAM
        )
        self.create_subscription(
            wire.LocalViewMsg,
            self.topic,
            lambda raw: pending.add(self, raw),
            topics.INBOX,
            raw=True,
        )


class PendingViews:
    """The views that arrived for one tick, decided together (see the module docstring)."""

    def __init__(
        self,
        robots: int,
        memory: Callable[[np.ndarray], Broadcast],
        decide: Decide,
        heard: Callable[[], None],
        drops: Drops,
    ) -> None:
        self.memory, self.decide, self.heard, self.drops = memory, decide, heard, drops
        self.leaders = memory(np.zeros(0, np.int64)).leaders
        self.views: dict[int, tuple[RobotNode, bytes]] = {}
        self.tick = -1
        self.expected = robots
        self.this_tick = 0
        self.received = 0

    def add(self, node: RobotNode, raw: bytes) -> None:
        self.heard()
        self.received += 1
        try:
            tick = wire.view_tick(raw)
        except wire.WireError as error:
            self.drops.drop("malformed LocalView", node.topic, str(error), node.topic)
            return
        if node.freshness.stale(tick):
            self.drops.drop("stale LocalView", node.topic, f"tick {tick} answered", node.topic)
            return
        if tick != self.tick:
            self.flush()
            if self.this_tick:
                self.expected = self.this_tick
            self.tick, self.this_tick = tick, 0
        if node.robot in self.views:
            self.flush()
        self.views[node.robot] = (node, raw)
        self.this_tick += 1
        if len(self.views) >= self.expected:
            self.flush()

    def flush(self) -> None:
        """Decide the pending views now and publish each robot's command on its own topic."""
        if not self.views:
            return
        pending = [self.views[robot] for robot in sorted(self.views)]
        self.views.clear()
        decoded, errors = wire.robot_views_from_raw([raw for _, raw in pending], self.leaders)
        if any(errors):
            for (node, _), error in zip(pending, errors, strict=True):
                if error:
                    self.drops.drop("malformed LocalView", node.topic, error, node.topic)
            pending = [view for view, error in zip(pending, errors, strict=True) if not error]
            if not pending:
                return
            decoded, _ = wire.robot_views_from_raw([raw for _, raw in pending], self.leaders)
        ids = np.array([node.robot for node, _ in pending], np.int64)
        view = wire.robot_views_batch(decoded, self.memory(ids))
        decision = self.decide(ids, view)
        stamp = Time(
            sec=int(decoded.fields["header.stamp.sec"][0]),
            nanosec=int(decoded.fields["header.stamp.nanosec"][0]),
        )
        answers = wire.robot_commands_to_raw(
            view.tick, ids, decision.command, decision.broadcast, stamp
        )
        for (node, _), answer in zip(pending, answers, strict=True):
            node.freshness.answered(view.tick)
            node.command.publish(answer)
