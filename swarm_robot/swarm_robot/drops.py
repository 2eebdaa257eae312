"""Malformed messages: dropped, counted, and reported by a throttled warning naming the sender.

Anyone on the DDS domain can publish on a swarm topic, and a robot process started with
another leader count sends well-formed messages of the wrong shape; neither may crash a node.
Decoding (swarm_robot.wire) raises WireError; `Drops.decode` turns that into a drop and a
warning at most once per `period` seconds per (message kind, sender).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TypeVar

from rclpy.node import Node

from swarm_robot.wire import WireError

T = TypeVar("T")

PERIOD = 5.0
"""s between two warnings about the same kind of message from the same sender."""
REMEMBERED = 1000
"""(kind, sender) pairs remembered for throttling; a publisher inventing senders resets it."""


class Drops:
    """The malformed messages one node dropped, and their warnings."""

    def __init__(self, node: Node, period: float = PERIOD) -> None:
        self.node = node
        self.period = period
        self.count = 0
        self.warned: dict[tuple[str, str], float] = {}

    def decode(self, kind: str, sender: Callable[[], str], decode: Callable[[], T]) -> T | None:
        """decode(), or None for a message it refuses (dropped, counted, warned about)."""
        try:
            return decode()
        except WireError as error:
            self.drop(kind, sender(), str(error))
            return None

    def publishers(self, topic: str) -> str:
        """`topic` and the nodes publishing on it: the sender of a message that names none."""
        nodes = sorted(
            f"{p.node_namespace.rstrip('/')}/{p.node_name}"
            for p in self.node.get_publishers_info_by_topic(topic)
        )
        return f"{topic} (published by {', '.join(nodes) or 'nobody known'})"

    def drop(self, kind: str, sender: str, problem: str) -> None:
        self.count += 1
        now, key = time.monotonic(), (kind, sender)
        if now - self.warned.get(key, -self.period) < self.period:
            return
        if len(self.warned) >= REMEMBERED:
            self.warned.clear()
        self.warned[key] = now
        self.node.get_logger().warning(
            f"malformed {kind} from {sender} dropped: {problem} ({self.count} dropped so far)"
        )
