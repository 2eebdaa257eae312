"""`ros2 run swarm_world world`: the simulated world as a ROS 2 node, and the radio medium.

Each tick it senses (range, line of sight, relative poses), sends every robot process the
local views of its robots (neighbours' broadcasts of the previous tick included), collects the
commands and new broadcasts, steps the physics, injects failures and drags the leaders. It
publishes /clock, ground truth, failure events and markers. See swarm_robot.topics for the
contract a bridge to real robots implements.

The run has a token (`run`, default a random one) carried in every ground truth: the world
stops only on a disconnection report of its own run. A world that sees another world's
ground truth on its domain before it starts ticking refuses to run (exit 1).

Lockstep (default): tick k waits until every live robot answered tick k, or `step_timeout`
passes (the missing answers count as lost messages). Real time: ticks at tick_rate Hz of wall
time and applies the newest command of each robot, as a real radio would: a tick starts on
the wall clock and ends when every live robot answered or its period is over; one that
overruns still takes every answer already waiting, and a world more than a period behind
starts the next tick at once, without catching up (it counts late ticks and the answers that
missed their tick). The two are timing objects (swarm_world.timing). Malformed commands, or
ones made for another leader count, are dropped with a throttled warning naming the claimed
sender (swarm_robot.drops).
"""

from __future__ import annotations

import secrets
import sys
import time
from dataclasses import dataclass, field

import numpy as np
import rclpy
from builtin_interfaces.msg import Time
from rclpy.executors import Executor, ExternalShutdownException
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.subscription import Subscription
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray

from swarm_msgs.msg import (
    CommandBatch,
    DisconnectionReport,
    FailureEvent,
    GroundTruth,
    Join,
    RobotCommand,
)
from swarm_robot import ros_params, topics, wire
from swarm_robot.drops import Drops
from swarm_robot.local_view import Broadcast, LocalView
from swarm_robot.schema import Limit, Schema
from swarm_world.markers import swarm_markers
from swarm_world.motion.physics import DiscPhysics
from swarm_world.scenario import SCHEMA as SCENARIO_SCHEMA
from swarm_world.scenario import Scenario
from swarm_world.sensing.medium import Medium, distinct_heard, select
from swarm_world.timing import TIMINGS, Lockstep, RealTime
from swarm_world.world import World

MODES = tuple(TIMINGS)

RESEND_EVERY = 0.25
"""Share of step_timeout after which, and as often again, a lockstep tick sends its views once
more to a process that has not answered (a flood on its views topic may have pushed the first
copy out of its queue; a copy of a tick it already answered is dropped unread)."""

TRUTH_GRACE = 10.0
"""s the world waits before tick 0 for its ground truth to have a subscriber (the evaluator)."""


@dataclass(frozen=True)
class WorldOptions:
    """The world node's own parameters (besides the Scenario keys); see OPTIONS."""

    mode: str = "lockstep"
    step_timeout: float = 2.0
    robot_timeout: float = 5.0
    start_timeout: float = 120.0
    truth_every: int = 1
    markers_every: int = 30
    run: str = ""

    def __post_init__(self) -> None:
        OPTIONS.validate(self)


OPTIONS = Schema(
    WorldOptions,
    {
        "mode": Limit(
            "lockstep: wait for every answer; realtime: tick on the wall clock", choices=MODES
        ),
        "step_timeout": Limit(
            "lockstep: a tick waits at most this long for answers",
            "s",
            low=0,
            open_low=True,
            runtime=True,
        ),
        "robot_timeout": Limit(
            "a robot process silent this long loses its robots",
            "s",
            low=0,
            open_low=True,
            runtime=True,
        ),
        "start_timeout": Limit("robot processes must join within this", "s", low=0, open_low=True),
        "truth_every": Limit(
            "ground truth every this many ticks (0: never)", "ticks", low=0, runtime=True
        ),
        "markers_every": Limit(
            "markers every this many ticks (0: never)", "ticks", low=0, runtime=True
        ),
        "run": Limit("token of the run in its ground truth (empty: a random one)"),
    },
)


class SecondWorld(RuntimeError):
    """Another world publishes ground truth on this domain."""


@dataclass
class Host:
    """A robot process: its robots, how to reach them, when it was last heard (wall s)."""

    name: str
    ids: np.ndarray
    per_robot: bool
    publishers: dict[int, Publisher] = field(default_factory=dict)
    commands: list[Subscription] = field(default_factory=list)
    last_heard: float = field(default_factory=time.monotonic)
    lost: bool = False
    outbox: list[tuple[Publisher, object]] = field(default_factory=list)  # this tick's views

    def send(self) -> None:
        for publisher, msg in self.outbox:
            publisher.publish(msg)


def stamp(seconds: float) -> Time:
    whole = int(seconds)
    return Time(sec=whole, nanosec=int(round((seconds - whole) * 1e9)))


class WorldNode(Node):
    """Owns the World; talks to robot processes only through local views and commands."""

    def __init__(self, physics: type = DiscPhysics) -> None:
        super().__init__("world")
        self.scenario = Scenario.from_dict(ros_params.declare(self, SCENARIO_SCHEMA))
        self.options = WorldOptions(**ros_params.declare(self, OPTIONS))
        ros_params.watch(self, OPTIONS, lambda: self.options, self.set_options)

        s = self.scenario
        self.world = World(s, physics)
        self.broadcasts = Broadcast.initial(s.robots, s.leaders)
        self.medium = Medium(s)
        wire.warm_up(s.leaders)
        self.commands = np.zeros((s.robots, 2))
        self.answered = np.zeros(s.robots, bool)
        self.silent = np.zeros(s.robots, bool)
        self.hosted = np.zeros(s.robots, bool)
        self.owner: dict[int, Host] = {}
        self.hosts: dict[str, Host] = {}
        self.tick = 0
        self.stop_reason = ""
        self.lost_messages = 0
        self.run_token = self.options.run or secrets.token_hex(6)
        self.late_ticks = 0
        self.late_answers = 0
        self.received = 0
        self.robot_answers: dict[int, bytes] = {}
        self.resends = 0
        self.drops = Drops(self)

        self.clock = self.create_publisher(Clock, "/clock", topics.reliable(10))
        self.truth = self.create_publisher(GroundTruth, topics.GROUND_TRUTH, topics.TRUTH)
        self.failures = self.create_publisher(FailureEvent, topics.FAILURES, topics.latched())
        self.markers = self.create_publisher(MarkerArray, topics.MARKERS, topics.reliable(2))
        self.create_subscription(Join, topics.JOIN, self.on_join, topics.latched())
        self.create_subscription(
            CommandBatch, topics.COMMANDS, self.on_commands, topics.INBOX, raw=True
        )
        self.create_subscription(
            DisconnectionReport, topics.DISCONNECTION, self.on_report, topics.latched(1)
        )
        self.get_logger().info(
            f"world: {s.robots} robots, {s.leaders} leaders, failure rate {s.failure_rate}/s, "
            f"seed {s.seed}, {self.timing.name}; waiting for robot processes on {topics.JOIN}"
        )

    def set_options(self, options: WorldOptions) -> None:
        self.options = options
        self.get_logger().info(f"options now {options}")

    @property
    def timing(self) -> Lockstep | RealTime:
        return TIMINGS[self.options.mode]

    # --- robot processes -------------------------------------------------------------

    def on_join(self, msg: Join) -> None:
        if msg.name in self.hosts:
            self.get_logger().error(
                f"join from {msg.name!r} ignored: a process of that name joined"
            )
            return
        ids = np.asarray(msg.ids, dtype=np.int64)
        if ids.size == 0 or ids.max() >= self.scenario.robots:
            self.get_logger().error(
                f"join from {msg.name!r}: ids outside 0..{self.scenario.robots - 1}"
            )
            return
        taken = [int(i) for i in ids if int(i) in self.owner]
        if taken:
            self.get_logger().error(f"join from {msg.name!r}: robots {taken[:5]} already hosted")
            return
        host = Host(msg.name, ids, msg.per_robot)
        if host.per_robot:
            for robot in ids.tolist():
                host.publishers[robot] = self.create_publisher(
                    wire.LocalViewMsg, topics.robot_views(robot), topics.STREAM
                )
                host.commands.append(
                    self.create_subscription(
                        RobotCommand,
                        topics.robot_command(robot),
                        self.on_robot_command,
                        topics.INBOX,
                        raw=True,
                    )
                )
        else:
            host.publishers[-1] = self.create_publisher(
                wire.LocalViewBatch, topics.batch_views(host.name), topics.STREAM
            )
        self.hosts[host.name] = host
        self.owner.update({robot: host for robot in ids.tolist()})
        self.hosted[ids] = True
        self.get_logger().info(
            f"joined: {host.name} with {ids.size} robots "
            f"({'per robot' if host.per_robot else 'batch'}); "
            f"{len(self.owner)}/{self.scenario.robots} robots hosted"
        )

    def accept(self, ids: np.ndarray, command: np.ndarray, said: Broadcast) -> None:
        """Store the answers of robots `ids` (to a tick the timing takes); those of robots not
        hosted here or no longer alive are dropped."""
        inside = ids < self.scenario.robots
        safe = np.where(inside, ids, 0)
        keep = inside & self.hosted[safe] & self.world.alive[safe]
        if not keep.all():
            ids, command, said = ids[keep], command[keep], said.take(keep)
        self.commands[ids] = command
        self.broadcasts.put(ids, said)
        self.answered[ids] = True
        if ids.size:
            self.owner[int(ids[0])].last_heard = time.monotonic()

    def sender(self, ids: object) -> str:
        """Who a message claims to come from: the processes hosting robots `ids`."""
        robots = np.asarray(ids, dtype=np.int64).tolist()
        names = sorted({self.owner[robot].name for robot in robots if robot in self.owner})
        if names:
            return f"robot process {', '.join(names)} (robots {robots[:5]}...)"
        return f"a publisher of robots {robots[:5]}, which no process hosts"

    def on_commands(self, raw: bytes) -> None:
        """Take a serialized CommandBatch of this tick (the timing says which it takes)."""
        self.received += 1
        sent = self.drops.decode(
            "CommandBatch", lambda: topics.COMMANDS, lambda: wire.command_fields(raw)
        )
        if sent is None or not self.timing.takes(int(sent["tick"][0]), self.tick):
            return
        decoded = self.drops.decode(
            "CommandBatch",
            lambda: self.sender(sent["ids"]),
            lambda: wire.commands_from_fields(sent, self.scenario.leaders),
        )
        if decoded is not None:
            self.accept(*decoded)

    def on_robot_command(self, raw: bytes) -> None:
        """Keep a robot's answer (the newest, serialized) until the tick's answers are
        accepted at once."""
        self.received += 1
        sent = self.drops.decode(
            "RobotCommand", lambda: "a per-robot command topic", lambda: wire.command_sender(raw)
        )
        if sent is None:
            return
        tick, robot = sent
        host = self.owner.get(robot)
        if host is None or not self.timing.takes(tick, self.tick):
            return
        self.robot_answers[robot] = raw
        self.answered[robot] = True
        host.last_heard = time.monotonic()

    def accept_robot_answers(self) -> None:
        if not self.robot_answers:
            return
        senders, raws = list(self.robot_answers), list(self.robot_answers.values())
        self.robot_answers.clear()
        ids, command, said, errors = wire.robot_commands_from_raw(raws, self.scenario.leaders)
        for robot, error in zip(senders, errors, strict=True):
            if error:
                self.answered[robot] = False
                topic = topics.robot_command(robot)
                self.drops.drop("malformed RobotCommand", self.sender([robot]), error, topic)
        self.accept(ids, command, said)

    def on_report(self, msg: DisconnectionReport) -> None:
        if msg.run != self.run_token:
            self.get_logger().warning(
                f"disconnection report of run {msg.run!r} ignored (this is run {self.run_token})",
                throttle_duration_sec=5.0,
            )
            return
        if not self.stop_reason:
            self.stop_reason = (
                f"evaluator reported disconnection at tick {msg.tick}"
                if msg.disconnected
                else "evaluator ended the run"
            )

    # --- one tick --------------------------------------------------------------------

    def publish_views(self, view: LocalView, ids: np.ndarray, when: Time) -> None:
        """Each host gets the views of its live robots."""
        row = np.full(self.scenario.robots, -1)
        row[ids] = np.arange(ids.size)
        for host in self.hosts.values():
            rows = row[host.ids]
            rows = np.sort(rows[rows >= 0])
            if host.lost or rows.size == 0:
                continue
            part = view if rows.size == view.robots else select(view, rows)
            if host.per_robot:
                robots = ids[rows]
                views = wire.robot_views_to_raw(robots, part, when)
                host.outbox = [
                    (host.publishers[robot], raw)
                    for robot, raw in zip(robots.tolist(), views, strict=True)
                ]
            else:
                senders, heard_row, heard = distinct_heard(part)
                raw = wire.views_to_raw(ids[rows], part, senders, heard_row, heard, when)
                host.outbox = [(host.publishers[-1], raw)]
            host.send()

    def publish_state(self, when: Time) -> None:
        w = self.world
        truth = w.ground_truth()
        self.clock.publish(Clock(clock=when))
        if self.options.truth_every and truth.tick % self.options.truth_every == 0:
            s = self.scenario
            boundary = self.broadcasts.large_boundary[truth.ids]
            ranges = (s.radio_range, s.robot_radius)
            self.truth.publish(
                wire.truth_to_raw(truth, boundary, when, self.run_token, s.robots, ranges)
            )
        if self.options.markers_every and truth.tick % self.options.markers_every == 0:
            boundary = self.broadcasts.large_boundary[truth.ids]
            self.markers.publish(
                swarm_markers(truth, w.true_links, boundary, when, self.scenario.robot_radius)
            )

    def publish_failures(self, ids: np.ndarray, reason: str) -> None:
        if ids.size:
            msg = FailureEvent(tick=self.world.tick, reason=reason)
            msg.header.stamp = stamp(self.world.time)
            msg.ids = wire.packed(ids, np.uint32)
            self.failures.publish(msg)

    def wait_for_answers(self, executor: Executor, live: np.ndarray, deadline: float) -> None:
        every = RESEND_EVERY * self.options.step_timeout
        resend = time.monotonic() + every if self.timing.resends else deadline
        while time.monotonic() < deadline and not self.stop_reason and rclpy.ok():
            if self.answered[live].all():
                return
            if time.monotonic() > resend:
                self.resend_views(live)
                resend += every
            executor.spin_once(timeout_sec=max(0.0, min(0.05, deadline - time.monotonic())))
        self.drain(executor)

    def idle_until(self, executor: Executor, when: float) -> None:
        """Real time: the next tick starts on the wall clock, not when this one is done."""
        while time.monotonic() < when and not self.stop_reason and rclpy.ok():
            executor.spin_once(timeout_sec=max(0.0, min(0.05, when - time.monotonic())))

    def drain(self, executor: Executor) -> None:
        """Take the answers already waiting, even when the tick's time is up: a real-time
        world behind its schedule must still hear its robots (or it loses them all)."""
        received = -1
        while received != self.received and not self.stop_reason and rclpy.ok():
            received = self.received
            executor.spin_once(timeout_sec=0.0)

    def resend_views(self, live: np.ndarray) -> None:
        """This tick's views again, to the processes of the live robots that did not answer."""
        waiting = {self.owner[robot].name for robot in live[~self.answered[live]].tolist()}
        for name in waiting:
            self.hosts[name].send()
        self.resends += len(waiting)

    def drop_silent_hosts(self) -> None:
        """Robots of a process silent for robot_timeout fail (leaders keep being dragged)."""
        now = time.monotonic()
        for host in self.hosts.values():
            if host.lost or now - host.last_heard < self.options.robot_timeout:
                continue
            host.lost = True
            self.silent[host.ids] = True
            gone = host.ids[self.world.alive[host.ids] & (host.ids >= self.scenario.leaders)]
            self.get_logger().error(
                f"robot process {host.name} silent for {now - host.last_heard:.1f} s: "
                f"{gone.size} robots fail (process_lost)"
            )
            self.world.remove(np.sort(gone))
            self.publish_failures(np.sort(gone), "process_lost")

    def connected(self) -> bool:
        """Every view publisher has its subscriber and every robot's command subscription its
        publisher (matched, not only known to the graph), so that the first tick is not lost
        to DDS discovery."""
        views = all(
            pub.get_subscription_count() > 0
            for host in self.hosts.values()
            for pub in host.publishers.values()
        )
        commands = all(
            sub.get_publisher_count() > 0 for host in self.hosts.values() for sub in host.commands
        )
        batches = any(not host.per_robot for host in self.hosts.values())
        return views and commands and (not batches or self.count_publishers(topics.COMMANDS) > 0)

    def command_topics(self) -> list[str]:
        per_robot = [
            topics.robot_command(robot)
            for host in self.hosts.values()
            if host.per_robot
            for robot in host.ids.tolist()
        ]
        return [topics.COMMANDS, *per_robot]

    def subscribers(self, topic: str) -> set[str]:
        return {
            f"{i.node_namespace.rstrip('/')}/{i.node_name}"
            for i in self.get_subscriptions_info_by_topic(topic)
        }

    def unrecorded(self) -> list[str]:
        """The topics this world publishes that a recorder of the whole run (a node that
        subscribes to the ground truth and to the robots' commands) does not subscribe to yet."""
        commands = set().union(*map(self.subscribers, self.command_topics()))
        recorders = commands & self.subscribers(topics.GROUND_TRUTH)
        if not recorders:
            return []
        published = [self.clock, self.truth, self.failures, self.markers]
        published += [pub for host in self.hosts.values() for pub in host.publishers.values()]
        return [p.topic_name for p in published if not recorders <= self.subscribers(p.topic_name)]

    def unready(self) -> list[str]:
        """What tick 0 still waits for: the evaluator, a recorder of the whole run."""
        truth = [] if self.truth.get_subscription_count() else [topics.GROUND_TRUTH]
        waiting = [f"nobody subscribes to {topic}" for topic in truth]
        return waiting + [f"a recorder is not on {topic}" for topic in self.unrecorded()]

    def wait_for_listener(self, executor: Executor) -> None:
        """Give the ground truth's subscribers (the evaluator) and the recorders of the whole
        run up to TRUTH_GRACE s to be matched, so that a slow DDS discovery on a loaded machine
        does not hide tick 0 and the first ticks from them; after that the world starts anyway,
        with a warning."""
        deadline = time.monotonic() + TRUTH_GRACE
        while (waiting := self.unready()) and rclpy.ok():
            self.alone()
            if time.monotonic() > deadline:
                self.get_logger().warning(
                    f"after {TRUTH_GRACE:g} s {'; '.join(waiting[:3])}: starting anyway "
                    "(the run is not seen from its first tick)"
                )
                return
            executor.spin_once(timeout_sec=0.1)

    def alone(self) -> None:
        """SecondWorld if another publisher of ground truth is in the graph."""
        if self.count_publishers(topics.GROUND_TRUTH) > 1:
            raise SecondWorld(
                f"another world publishes {topics.GROUND_TRUTH} on this domain; refusing to run "
                "(give each run its own ROS_DOMAIN_ID)"
            )

    def run(self, executor: Executor) -> None:
        """Wait for every robot to be hosted, then tick until the run ends."""
        deadline = time.monotonic() + self.options.start_timeout
        while len(self.owner) < self.scenario.robots and rclpy.ok():
            self.alone()
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"only {len(self.owner)} of {self.scenario.robots} robots "
                    f"joined within {self.options.start_timeout} s"
                )
            executor.spin_once(timeout_sec=0.1)
        while not self.connected() and rclpy.ok():
            self.alone()
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"robot topics not matched within {self.options.start_timeout} s"
                )
            executor.spin_once(timeout_sec=0.1)
        self.wait_for_listener(executor)
        self.alone()
        for host in self.hosts.values():
            host.last_heard = time.monotonic()
        self.get_logger().info("all robots hosted; running")
        limit = int(round(self.scenario.max_time * self.scenario.tick_rate))
        period = 1.0 / self.scenario.tick_rate
        next_tick = time.monotonic()
        while rclpy.ok() and not self.stop_reason:
            if self.timing.paced:
                self.idle_until(executor, next_tick)
            self.step_once(executor, period, next_tick)
            next_tick += period
            if self.timing.paced and time.monotonic() > next_tick + period:
                self.late_ticks += 1
                next_tick = time.monotonic()
            if self.world.tick > limit:
                self.stop_reason = f"max_time {self.scenario.max_time} s reached"
            elif len(self.world.ids) == 0:
                self.stop_reason = "no robot left"
        self.get_logger().info(
            f"stopped at tick {self.world.tick} (t = {self.world.time:.2f} s): {self.stop_reason}; "
            f"{len(self.world.ids)} robots alive, {self.lost_messages} answers lost, "
            f"views resent {self.resends} times; "
            f"real time: {self.late_answers} answers late, {self.late_ticks} ticks late"
        )

    def step_once(self, executor: Executor, period: float, next_tick: float) -> None:
        w = self.world
        self.tick = w.tick
        when = stamp(w.time)
        sensing = w.sense()
        view = self.medium.views(sensing, self.broadcasts, self.tick)
        self.answered[:] = False
        self.publish_views(view, sensing.ids, when)
        self.publish_state(when)
        deadline = self.timing.deadline(self.options.step_timeout, next_tick, period)
        live = sensing.ids[~self.silent[sensing.ids]]
        self.wait_for_answers(executor, live, deadline)
        if self.stop_reason:
            return
        self.accept_robot_answers()
        missing = live[~self.answered[live]]
        lost = self.timing.unanswered(self.commands, missing)
        if lost:
            self.lost_messages += lost
            self.get_logger().warning(
                f"tick {self.tick}: no answer within step_timeout from {missing.size} robots "
                f"({missing[:5].tolist()}...)",
                throttle_duration_sec=5.0,
            )
        else:
            self.late_answers += missing.size
        self.drop_silent_hosts()
        failed = w.step(self.commands[w.ids])
        self.publish_failures(failed, "random")


def main(argv: list[str] | None = None, physics: type = DiscPhysics) -> int:
    node = ros_params.start_node("world", argv, lambda: WorldNode(physics))
    if node is None:
        return 2
    with ros_params.spinning(node, executor=EventsExecutor()) as executor:
        try:
            node.run(executor)
        except (TimeoutError, SecondWorld) as error:
            node.get_logger().error(str(error))
            return 1
        except (KeyboardInterrupt, ExternalShutdownException):
            node.get_logger().info(f"interrupted at tick {node.world.tick}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
