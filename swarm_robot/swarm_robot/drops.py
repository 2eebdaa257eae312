"""Malformed and stale messages: dropped, counted, reported by a throttled warning naming the
sender.

Anyone on the DDS domain can publish on a swarm topic, and a robot process started with
another leader count sends well-formed messages of the wrong shape; neither may crash a node
nor stall a run. Decoding (swarm_robot.wire) raises WireError; `Drops.decode` turns that into a
drop and a warning at most once per `period` seconds per (kind, sender). `Freshness` drops
the copies of a view already answered before they are decoded.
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
STALE_WINDOW = 100
"""ticks before the newest answered one whose views are stale."""
REMEMBERED = 1000
"""(kind, sender) pairs remembered for throttling; a publisher inventing senders resets it."""


class Drops:
    """The malformed messages one node dropped, and their warnings."""

    def __init__(self, node: Node, period: float = PERIOD) -> None:
        self.node = node
        self.period = period
        self.count = 0
        self.warned: dict[tuple[str, str], float] = {}

    def decode(
        self, kind: str, sender: Callable[[], str], decode: Callable[[], T], topic: str = ""
    ) -> T | None:
        """decode(), or None for a message it refuses (dropped, counted, warned about)."""
        try:
            return decode()
        except WireError as error:
            self.drop(f"malformed {kind}", sender(), str(error), topic)
            return None

    def drop(self, what: str, sender: str, problem: str, topic: str = "") -> None:
        """Count a dropped message; warn unless `what` from `sender` was warned about lately.
        With `topic`, the warning names the nodes publishing on it too."""
        self.count += 1
        now, key = time.monotonic(), (what, sender)
        if now - self.warned.get(key, -self.period) < self.period:
            return
        if len(self.warned) >= REMEMBERED:
            self.warned.clear()
        self.warned[key] = now
        if topic:
            sender = f"{sender} (published by {self.publishers(topic)})"
        self.node.get_logger().warning(
            f"{what} from {sender} dropped: {problem} ({self.count} dropped so far)"
        )

    def publishers(self, topic: str) -> str:
        nodes = sorted(
            f"{p.node_namespace.rstrip('/')}/{p.node_name}"
            for p in self.node.get_publishers_info_by_topic(topic)
        )
        return ", ".join(nodes) or "nobody known"


class Freshness:
    """The newest tick a robot (or a batch of robots) answered. A view of that tick or of the
    STALE_WINDOW ticks before it is stale (a copy or a replay) and is dropped before decoding,
    so a flood of copies costs one cheap check per message and changes nothing; a tick further
    back is taken as a new run."""

    def __init__(self) -> None:
        self.last: int | None = None

    def stale(self, tick: int) -> bool:
        return self.last is not None and self.last - STALE_WINDOW < tick <= self.last

    def answered(self, tick: int) -> None:
        self.last = tick
