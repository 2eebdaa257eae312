"""`ros2 run swarm_robot robots`: one process hosting robots that run only their local rules.

mode `batch`: one node serves all robots of the process; it receives one LocalViewBatch per
tick on /swarm/<name>/views and answers with one CommandBatch on /swarm/commands.
mode `per_robot`: one rclpy node per robot (all in this process, so one DDS participant),
each on /robot_<id>/local_view and /robot_<id>/command.
Either way every robot's rules see its own local view and nothing else; what it remembers is
its own last broadcast. The process announces its robots on /swarm/join and exits cleanly
when the world has been silent for `silence_timeout` seconds after it started talking.
"""

from __future__ import annotations

import sys
import time

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from swarm_msgs.msg import CommandBatch, Join, LocalViewBatch, RobotCommand
from swarm_robot import controller, topics, wire
from swarm_robot.local_view import Broadcast, LocalView
from swarm_robot.params import STRATEGIES, ControllerParams, ParameterError
from swarm_robot.ros_params import declare_dataclass

MODES = ("batch", "per_robot")


class Robots:
    """The rules and the memory (last broadcasts) of the robots of this process."""

    def __init__(self, ids: np.ndarray, leaders: int, params: ControllerParams) -> None:
        self.ids = ids
        self.params = params
        self.memory = Broadcast.initial(ids.size, leaders)
        self.row = {int(robot): k for k, robot in enumerate(ids.tolist())}
        self.ignored = 0

    def decide(self, ids: np.ndarray, view: LocalView) -> controller.Decision:
        """One tick of robots `ids` (their views in `view`); remembers what they broadcast."""
        decision = controller.step(view, self.params)
        self.memory.put(self.rows(ids), decision.broadcast)
        self.ignored += int(decision.ignored.sum())
        return decision

    def rows(self, ids: np.ndarray) -> np.ndarray:
        return np.array([self.row[int(robot)] for robot in ids.tolist()], np.int64)


class RobotsNode(Node):
    """The process's main node: parameters, the join announcement, and batch mode."""

    def __init__(self) -> None:
        super().__init__("robots")
        strategy = self.declare_parameter("strategy", "all").value
        if strategy not in STRATEGIES:
            raise ParameterError(
                f"strategy: {strategy!r} not allowed; must be one of {', '.join(STRATEGIES)}"
            )
        values = declare_dataclass(self, ControllerParams.preset(strategy))
        self.params = ControllerParams.preset(strategy, **values)
        self.mode = self.declare_parameter("mode", "batch").value
        first = int(self.declare_parameter("first_id", 0).value)
        count = int(self.declare_parameter("count", 1).value)
        self.leaders = int(self.declare_parameter("leaders", 5).value)
        self.process = self.declare_parameter("process_name", f"robots_{first}").value
        self.silence_timeout = float(self.declare_parameter("silence_timeout", 10.0).value)
        if self.mode not in MODES:
            raise ParameterError(
                f"mode: {self.mode!r} not allowed; must be one of {', '.join(MODES)}"
            )
        if first < 0 or count < 1 or self.leaders < 1:
            raise ParameterError("first_id must be >= 0, count >= 1, leaders >= 1")
        if not self.silence_timeout > 0:
            raise ParameterError("silence_timeout must be > 0 (s)")
        self.robots = Robots(np.arange(first, first + count), self.leaders, self.params)
        self.last_heard: float | None = None
        self.commands = self.create_publisher(CommandBatch, topics.COMMANDS, topics.STREAM)
        self.join = self.create_publisher(Join, topics.JOIN, topics.latched())
        if self.mode == "batch":
            self.create_subscription(
                LocalViewBatch, topics.batch_views(self.process), self.on_views, topics.STREAM
            )
        controller.warm_up(self.leaders, self.params)
        self.announce()
        self.get_logger().info(
            f"{self.process}: robots {first}..{first + count - 1}, strategy {strategy}, "
            f"mode {self.mode}"
        )

    def announce(self) -> None:
        msg = Join(name=self.process, per_robot=self.mode == "per_robot")
        msg.ids = wire.packed(self.robots.ids, np.uint32)
        msg.header.stamp = self.get_clock().now().to_msg()
        self.join.publish(msg)

    def heard_world(self) -> None:
        self.last_heard = time.monotonic()

    def world_silent(self) -> bool:
        return (
            self.last_heard is not None
            and time.monotonic() - self.last_heard > self.silence_timeout
        )

    def on_views(self, msg: LocalViewBatch) -> None:
        self.heard_world()
        try:
            ids = np.asarray(msg.ids, dtype=np.int64)
            rows = self.robots.rows(ids)
            ids, view = wire.view_from_msg(msg, self.robots.memory.take(rows))
        except (wire.WireError, KeyError) as error:
            self.get_logger().warning(
                f"malformed LocalViewBatch dropped: {error}", throttle_duration_sec=5.0
            )
            return
        decision = self.robots.decide(ids, view)
        self.commands.publish(
            wire.commands_to_msg(
                msg.tick, ids, decision.command, decision.broadcast, msg.header.stamp
            )
        )


class RobotNode(Node):
    """One robot in per-robot mode: /robot_<id>/local_view in, /robot_<id>/command out."""

    def __init__(self, robot: int, robots: Robots, host: RobotsNode) -> None:
        super().__init__(f"robot_{robot}")
        self.robot = robot
        self.robots = robots
        self.host = host
        self.command = self.create_publisher(
            RobotCommand, topics.robot_command(robot), topics.STREAM
        )
        self.create_subscription(
            wire.LocalViewMsg, topics.robot_views(robot), self.on_view, topics.STREAM
        )

    def on_view(self, msg: wire.LocalViewMsg) -> None:
        self.host.heard_world()
        ids = np.array([self.robot])
        try:
            view = wire.single_view_from_msg(msg, self.robots.memory.take(self.robots.rows(ids)))
        except wire.WireError as error:
            self.get_logger().warning(
                f"malformed LocalView dropped: {error}", throttle_duration_sec=5.0
            )
            return
        decision = self.robots.decide(ids, view)
        self.command.publish(
            wire.single_command_to_msg(
                msg.tick, self.robot, decision.command, decision.broadcast, msg.header.stamp
            )
        )


def main(argv: list[str] | None = None) -> int:
    rclpy.init(args=argv)
    executor = SingleThreadedExecutor()
    try:
        host = RobotsNode()
    except (ParameterError, TypeError) as error:
        print(f"robots: bad parameter: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    nodes: list[Node] = [host]
    if host.mode == "per_robot":
        nodes += [RobotNode(int(robot), host.robots, host) for robot in host.robots.ids.tolist()]
    for node in nodes:
        executor.add_node(node)
    code = 0
    try:
        while rclpy.ok():
            executor.spin_once(timeout_sec=0.5)
            if host.world_silent():
                host.get_logger().info(
                    f"{host.process}: world silent for {host.silence_timeout} s; exiting"
                )
                break
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if host.robots.ignored:
            host.get_logger().info(
                f"{host.process}: ignored {host.robots.ignored} malformed broadcasts"
            )
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == "__main__":
    sys.exit(main())
