"""`ros2 run swarm_robot robots`: one process hosting robots that run only their local rules.

mode `batch`: one node serves all robots of the process; it receives one LocalViewBatch per
tick on /swarm/<name>/views and answers with one CommandBatch on /swarm/commands.
mode `per_robot`: one rclpy node per robot (all in this process, so one DDS participant),
each on /robot_<id>/local_view and /robot_<id>/command.
Either way every robot's rules see its own local view and nothing else; what it remembers is
its own last broadcast. The process is named by its node name (`-r __node:=robots_1`; swarm-launch
names them robots_0, robots_1, ...). It refuses to start (exit 1) when another process already
serves its views topic (the same name, or per robot the same first robot); otherwise it
announces its robots on /swarm/join and exits cleanly when the world has been silent for
`silence_timeout` seconds after it started talking.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass

import numpy as np
import rclpy
from rclpy.executors import Executor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from swarm_msgs.msg import CommandBatch, Join, LocalViewBatch
from swarm_robot import controller, ros_params, topics, wire
from swarm_robot.drops import Drops, Freshness
from swarm_robot.local_view import Broadcast, LocalView
from swarm_robot.params import SCHEMA as CONTROLLER_SCHEMA
from swarm_robot.params import STRATEGIES, ControllerParams
from swarm_robot.per_robot import PendingViews, RobotNode
from swarm_robot.schema import Limit, Relation, Schema

MODES = ("batch", "per_robot")
NAMESAKE_WINDOW = 1.0
"""s a starting process looks for another process serving its views topic."""
IDLE = 0.002
"""s without a new view after which a robots process decides the views it has (per_robot)."""


@dataclass(frozen=True)
class RobotsOptions:
    """A robot process's own parameters (besides the controller keys); see OPTIONS."""

    strategy: str = "all"
    leaders: int = 5
    mode: str = "batch"
    first_id: int = 0
    count: int = 1
    process_name: str = ""
    silence_timeout: float = 10.0

    def __post_init__(self) -> None:
        OPTIONS.validate(self)


def _valid_process_name(o: RobotsOptions) -> str | None:
    name = o.process_name
    if not name or (name[0].isalpha() and all(c.isalnum() or c == "_" for c in name)):
        return None
    return "letters, digits and _, starting with a letter (a topic name part)"


OPTIONS = Schema(
    RobotsOptions,
    {
        "strategy": Limit("controller preset", choices=STRATEGIES),
        "leaders": Limit("robots 0..leaders-1 are the leaders", low=1),
        "mode": Limit("batch: one node for all robots; per_robot: a node per robot", choices=MODES),
        "first_id": Limit("id of the first robot of this process", low=0),
        "count": Limit("robots in this process", low=1),
        "process_name": Limit(
            "name on /swarm/join and /swarm/<name>/views (empty: the node's name)"
        ),
        "silence_timeout": Limit(
            "exit once the world has been silent this long", "s", low=0, open_low=True, runtime=True
        ),
    },
    (Relation("process_name", _valid_process_name),),
)


class Robots:
    """The rules and the memory (last broadcasts) of the robots of this process."""

    def __init__(self, ids: np.ndarray, leaders: int, params: ControllerParams) -> None:
        self.ids = np.sort(ids)
        self.params = params
        self.memory = Broadcast.initial(ids.size, leaders)
        self.ignored = 0

    def decide(self, ids: np.ndarray, view: LocalView) -> controller.Decision:
        """One tick of robots `ids` (their views in `view`); remembers what they broadcast."""
        decision = controller.step(view, self.params)
        self.memory.put(self.rows(ids), decision.broadcast)
        self.ignored += int(decision.ignored.sum())
        return decision

    def rows(self, ids: np.ndarray) -> np.ndarray:
        """Memory rows of robots `ids`, all hosted here."""
        return np.searchsorted(self.ids, ids)

    def own(self, ids: np.ndarray) -> Broadcast:
        """The last broadcasts of robots `ids` (a message's ids); WireError if one is not
        hosted here."""
        rows = np.minimum(self.rows(ids), self.ids.size - 1)
        foreign = ids[self.ids[rows] != ids]
        if foreign.size:
            raise wire.WireError(f"robots {foreign[:5].tolist()} are not hosted here")
        return self.memory.take(rows)


class RobotsNode(Node):
    """The process's main node: parameters, the join announcement, and batch mode."""

    def __init__(self) -> None:
        super().__init__("robots")
        self.options = RobotsOptions(**ros_params.declare(self, OPTIONS))
        ros_params.watch(self, OPTIONS, lambda: self.options, self.set_options)
        o = self.options
        preset = asdict(ControllerParams.preset(o.strategy))
        self.params = ControllerParams(**ros_params.declare(self, CONTROLLER_SCHEMA, preset))
        self.mode, self.leaders = o.mode, o.leaders
        self.process = o.process_name or self.get_name()
        first, count = o.first_id, o.count
        self.robots = Robots(np.arange(first, first + count), self.leaders, self.params)
        self.last_heard: float | None = None
        self.drops = Drops(self)
        self.freshness = Freshness()
        self.commands = self.create_publisher(CommandBatch, topics.COMMANDS, topics.STREAM)
        self.join = self.create_publisher(Join, topics.JOIN, topics.latched())
        if self.mode == "batch":
            self.create_subscription(
                LocalViewBatch,
                topics.batch_views(self.process),
                self.on_views,
                topics.INBOX,
                raw=True,
            )
        controller.warm_up(self.leaders, self.params)
        wire.warm_up(self.leaders)
        self.get_logger().info(
            f"{self.process}: robots {first}..{first + count - 1}, strategy {o.strategy}, "
            f"mode {self.mode}"
        )

    def set_options(self, options: RobotsOptions) -> None:
        self.options = options
        self.get_logger().info(f"options now {options}")

    def namesake(self, executor: Executor) -> bool:
        """Whether another robots process announced this one's name or any of its robots on
        /swarm/join (latched, so seen within NAMESAKE_WINDOW s of starting); if so it is
        logged as an error. Other subscribers of the process's topics (a recorder, `ros2 topic
        echo`, a replaying intruder) are no namesakes."""
        clashes: list[str] = []

        def on_join(msg: Join) -> None:
            shared = np.intersect1d(np.asarray(msg.ids, dtype=np.int64), self.robots.ids)
            if msg.name == self.process:
                clashes.append(f"the name {msg.name}")
            elif shared.size:
                clashes.append(f"robots {shared[:5].tolist()} (as {msg.name})")

        joins = self.create_subscription(Join, topics.JOIN, on_join, topics.latched())
        deadline = time.monotonic() + NAMESAKE_WINDOW
        while time.monotonic() < deadline and not clashes:
            executor.spin_once(timeout_sec=0.1)
        self.destroy_subscription(joins)
        if clashes:
            self.get_logger().error(
                f"another robots process already announced {clashes[0]} on {topics.JOIN}; "
                "refusing to start (give each process its own name, -r __node:=NAME, and its "
                "own robots)"
            )
        return bool(clashes)

    def serve(self, executor: Executor, pending: PendingViews | None) -> None:
        """Answer the world until it has been silent for silence_timeout; in per_robot mode,
        decide the pending views once the executor has had nothing new for IDLE s."""
        while rclpy.ok():
            received = pending.received if pending else 0
            executor.spin_once(timeout_sec=IDLE if pending and pending.views else 0.5)
            if pending and pending.received == received:
                pending.flush()
            if self.world_silent():
                self.get_logger().info(
                    f"{self.process}: world silent for {self.options.silence_timeout} s; exiting"
                )
                return

    def announce(self) -> None:
        msg = Join(name=self.process, per_robot=self.mode == "per_robot")
        msg.ids = wire.packed(self.robots.ids, np.uint32)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.join.publish(msg)

    def pending_views(self) -> PendingViews | None:
        """In per_robot mode, where the robot nodes' views wait to be decided together."""
        if self.mode != "per_robot":
            return None
        return PendingViews(
            self.robots.ids.size, self.robots.own, self.robots.decide, self.heard_world, self.drops
        )

    def heard_world(self) -> None:
        self.last_heard = time.monotonic()

    def world_silent(self) -> bool:
        return (
            self.last_heard is not None
            and time.monotonic() - self.last_heard > self.options.silence_timeout
        )

    def on_views(self, raw: bytes) -> None:
        """Decide a serialized LocalViewBatch and answer with a serialized CommandBatch."""
        self.heard_world()
        topic = topics.batch_views(self.process)
        header = self.drops.decode(
            "LocalViewBatch", lambda: topic, lambda: wire.views_header(raw), topic
        )
        if header is None:
            return
        tick, stamp = header
        if self.freshness.stale(tick):
            self.drops.drop("stale LocalViewBatch", topic, f"tick {tick} answered", topic)
            return
        decoded = self.drops.decode(
            "LocalViewBatch",
            lambda: topic,
            lambda: wire.views_from_raw(raw, self.robots.own),
            topic,
        )
        if decoded is None:
            return
        self.freshness.answered(tick)
        ids, view = decoded
        decision = self.robots.decide(ids, view)
        self.commands.publish(
            wire.commands_to_raw(tick, ids, decision.command, decision.broadcast, stamp)
        )


def main(argv: list[str] | None = None) -> int:
    host = ros_params.start_node("robots", argv, RobotsNode)
    if host is None:
        return 2
    pending = host.pending_views()
    nodes: list[Node] = [host]
    if pending is not None:
        nodes += [RobotNode(int(robot), pending) for robot in host.robots.ids.tolist()]
    with ros_params.spinning(*nodes, executor=EventsExecutor()) as executor:
        if host.namesake(executor):
            return 1
        host.announce()
        try:
            host.serve(executor, pending)
        finally:
            if host.robots.ignored:
                host.get_logger().info(
                    f"{host.process}: ignored {host.robots.ignored} malformed broadcasts"
                )
    return 0


if __name__ == "__main__":
    sys.exit(main())
