"""`ros2 run swarm_eval recorder`: records topics into a rosbag2 bag (MCAP storage).

    recorder --ros-args -p bag:=DIR [-p topics:="[/clock, /swarm/ground_truth]"]
                        [-p all_topics:=true] [-p flush_period:=1.0]
    recorder --bag DIR [--all-topics]        (the same, as plain arguments)

The bag is what `ros2 bag record -s mcap -o DIR` writes (see swarm_eval.bags.bag): DIR/DIR_0.mcap
and DIR/metadata.yaml. Default topics: /clock, /swarm/ground_truth, /swarm/failures,
/swarm/disconnection and /swarm/markers (for Foxglove, docs/foxglove_layout.json);
`all_topics` records every visible topic it discovers, including every robot's local views
and commands.

A topic is subscribed once a publisher of it is discovered, like rosbag2 does: reliable if
all its publishers are, transient local if all are (so latched failure events and the
disconnection report are never missed), with a deep queue. The graph is checked every 0.1 s
while one of `topics` is still missing, and always with `all_topics`. Start the recorder
before the robot processes (the world only ticks once they joined) and it sees the run from
tick 0; it logs `recording <topic>` for each subscription. With `all_topics` it subscribes to
the ground truth and the robots' commands, and a world then waits before tick 0 until the
recorder subscribes to every topic the world publishes (the views topics appear only when
robot processes join), so every topic's first recorded message is that of tick 0.
Subscriptions are raw: the CDR bytes go to the file without deserialization. Its timers run
on the steady clock, whatever use_sim_time says.

Times: log_time is the DDS receive time of the message and publish_time its DDS source
timestamp (both wall clock, ns since the epoch, from the rmw message info; the time of the
callback when the middleware gives none). Header stamps (sim time) stay inside the messages.

Nothing is lost on Ctrl-C or SIGTERM: the recorder finishes the MCAP file (summary, footer)
and writes metadata.yaml. It finishes a chunk at least every `flush_period` s and at 1 MiB,
and the file is unbuffered, so after a SIGKILL everything up to the last finished chunk is
in the file: `swarm-bag-recover DIR` then makes the bag readable again.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.topic_or_service_is_hidden import topic_or_service_is_hidden
from rclpy.utilities import remove_ros_args

from swarm_eval.bags.bag import BagError, BagWriter, qos_dict
from swarm_eval.config import output_dir
from swarm_robot import ros_params, topics
from swarm_robot.schema import ConfigError, Limit, Relation, Schema

DEFAULT_TOPICS = [
    "/clock",
    topics.GROUND_TRUTH,
    topics.FAILURES,
    topics.DISCONNECTION,
    topics.MARKERS,
]
QUEUE_DEPTH = 1000
"""Messages the middleware keeps per topic while the recorder is busy."""
DISCOVERY_PERIOD = 0.1
"""s between graph checks (while a requested topic is missing, or always with all_topics)."""


@dataclass(frozen=True)
class RecorderOptions:
    """The recorder's parameters; see OPTIONS."""

    bag: str = ""
    topics: list[str] = field(default_factory=lambda: list(DEFAULT_TOPICS))
    all_topics: bool = False
    flush_period: float = 1.0

    def __post_init__(self) -> None:
        OPTIONS.validate(self)


def _writable_bag(o: RecorderOptions) -> str | None:
    if not o.bag:
        return "a directory for the bag (-p bag:=DIR or --bag DIR)"
    try:
        output_dir("bag", o.bag)
    except ConfigError as error:
        return f"a directory that can be written ({error.problem})"
    return None


OPTIONS = Schema(
    RecorderOptions,
    {
        "bag": Limit("bag directory (rosbag2, MCAP storage)"),
        "topics": Limit("topics to record"),
        "all_topics": Limit("record every visible topic"),
        "flush_period": Limit("a chunk is finished at least this often", "s", low=0, open_low=True),
    },
    (Relation("bag", _writable_bag),),
)


def message_class(type_name: str) -> type:
    """The Python class of 'pkg/msg/Type'."""
    package, namespace, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.{namespace}"), name)


def request_qos(offers: list[QoSProfile]) -> QoSProfile:
    """A subscription QoS that matches every offer (rosbag2's adapt_request_to_offers)."""
    reliable = all(o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
    latched = all(o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=QUEUE_DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


class RecorderNode(Node):
    """Subscribes raw to the wanted topics as their publishers appear and writes the bag."""

    def __init__(self, bag: str = "", all_topics: bool = False) -> None:
        super().__init__("recorder")
        values = ros_params.declare(self, OPTIONS, {"bag": bag, "all_topics": all_topics})
        o = RecorderOptions(**values)
        self.wanted, self.all_topics, flush_period = set(o.topics), o.all_topics, o.flush_period
        try:
            self.bag = BagWriter(o.bag)
        except (BagError, OSError) as error:
            raise ConfigError("bag", str(error)) from error
        self.skipped: set[str] = set()
        wall = Clock(clock_type=ClockType.STEADY_TIME)  # whatever use_sim_time says
        self.create_timer(DISCOVERY_PERIOD, self.poll, clock=wall)
        self.create_timer(flush_period, self.bag.flush, clock=wall)
        self.get_logger().info(
            f"recorder: {'all topics' if self.all_topics else ', '.join(sorted(self.wanted))} "
            f"-> {self.bag.path}"
        )
        self.poll()

    def poll(self) -> None:
        """Check the graph while a requested topic is missing, or always with all_topics."""
        if self.all_topics or not self.wanted <= set(self.bag.topics) | self.skipped:
            self.discover()

    def is_wanted(self, name: str) -> bool:
        if name in self.bag.topics or name in self.skipped:
            return False
        return not topic_or_service_is_hidden(name) if self.all_topics else name in self.wanted

    def discover(self) -> None:
        """Subscribe to every wanted topic that has a publisher now."""
        for name, types in self.get_topic_names_and_types():
            if not self.is_wanted(name):
                continue
            offers = [p.qos_profile for p in self.get_publishers_info_by_topic(name)]
            if offers:
                self.subscribe(name, types, offers)

    def subscribe(self, name: str, types: list[str], offers: list[QoSProfile]) -> None:
        if len(types) != 1:
            self.get_logger().warning(f"not recording {name}: several types {types}")
            self.skipped.add(name)
            return
        try:
            msg_type = message_class(types[0])
            channel = self.bag.add_topic(name, types[0], [qos_dict(o) for o in offers])
        except (BagError, ImportError, AttributeError, ValueError) as error:
            self.get_logger().warning(f"not recording {name}: {error}")
            self.skipped.add(name)
            return
        self.create_subscription(
            msg_type, name, self.writer(channel), request_qos(offers), raw=True
        )
        self.get_logger().info(f"recording {name} ({types[0]})")

    def writer(self, channel: int) -> Callable[[bytes, dict[str, Any]], None]:
        """The raw callback of one channel."""
        write = self.bag.write

        def record(data: bytes, info: dict[str, Any]) -> None:
            received = info.get("received_timestamp") or time.time_ns()
            write(channel, received, info.get("source_timestamp") or received, data)

        return record


def parse_arguments(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="recorder", description="Record topics into a bag.")
    parser.add_argument("--bag", default="", help="bag directory (same as -p bag:=DIR)")
    parser.add_argument("--all-topics", action="store_true", help="same as -p all_topics:=true")
    return parser.parse_args(remove_ros_args(argv)[1:])


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv if argv is None else argv
    args = parse_arguments(argv)
    node = ros_params.start_node("recorder", argv, lambda: RecorderNode(args.bag, args.all_topics))
    if node is None:
        return 2
    with ros_params.spinning(node) as executor:
        try:
            executor.spin()
        finally:
            node.bag.close()
            counts = ", ".join(f"{t.name} {t.message_count}" for t in node.bag.topics.values())
            print(f"recorder: wrote {node.bag.path} ({counts or 'no topics'})", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
