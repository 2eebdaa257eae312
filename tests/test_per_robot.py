"""Per-robot mode at speed: a node per robot in real time through swarm-launch, and the
robot nodes themselves (light, and deciding a tick's views in one batched call).

The world of a real-time run that falls behind its schedule must still hear its robots: it
used to wait for answers only until the tick's deadline, which it had already passed, so 60
per-robot nodes in 2 processes lost 57 of 60 robots to process_lost (20 robots worked).
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
import rclpy
from rclpy.experimental import EventsExecutor

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_msgs.msg import RobotCommand
from swarm_robot import controller, topics, wire
from swarm_robot.drops import Drops
from swarm_robot.per_robot import PendingViews, RobotNode
from swarm_world.sensing.medium import select

pytestmark = pytest.mark.timeout(300)


def launch(tmp_path: Path, domain: int, *args: str) -> tuple[dict, str]:
    """swarm-launch to its end: the result it printed and the world's log."""
    log_dir = tmp_path / "logs"
    done = subprocess.run(
        ["swarm-launch", "--log-dir", str(log_dir), "--domain-id", str(domain), *args],
        capture_output=True,
        text=True,
        timeout=240,
        stdin=subprocess.DEVNULL,
    )
    world = (log_dir / "world.log").read_text()
    assert done.returncode == 0, done.stderr + world[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1]), world


def test_sixty_per_robot_nodes_in_real_time_keep_every_robot(tmp_path, ros_domain_id):
    result, world = launch(
        tmp_path,
        ros_domain_id,
        "--robots",
        "60",
        "--leaders",
        "3",
        "--processes",
        "2",
        "--mode",
        "per_robot",
        "--realtime",
        "--max-time",
        "10",
    )
    assert "process_lost" not in world
    assert result["alive"] == 60 and result["steps"] == 600
    late = int(re.search(r"(\d+) answers late", world)[1])
    assert late < 0.75 * 600 * 60, "on a busy machine a third of them miss their tick; not all"


def test_robot_nodes_are_light_and_decide_a_tick_in_one_call():
    """Three robot nodes over real DDS: no parameter services, no /clock subscription even
    under use_sim_time:=true, and their views of one tick decided in a single rules call whose
    commands come back on each robot's own topic."""
    scenario, params = load_trial(None, robots=12, leaders=2, seed=3)
    trial = Trial(scenario, params)
    for _ in range(5):
        trial.step()
    view = trial.medium.views(trial.world.sense(), trial.broadcasts, trial.tick)
    robots = np.array([4, 7, 9])
    part = select(view, robots)
    calls = []

    def decide(ids, batch):
        calls.append(ids.tolist())
        return controller.step(batch, params)

    rclpy.init(args=["--ros-args", "-p", "use_sim_time:=true"])
    try:
        host = rclpy.create_node("robots")
        pending = PendingViews(3, lambda ids: part.own, decide, lambda: None, Drops(host))
        nodes = [RobotNode(int(robot), pending) for robot in robots]
        world = rclpy.create_node("fake_world")
        answers = {}
        for robot in robots.tolist():
            world.create_subscription(
                RobotCommand,
                topics.robot_command(robot),
                lambda msg: answers.__setitem__(msg.id, msg),
                topics.STREAM,
            )
        views = [
            world.create_publisher(wire.LocalViewMsg, topics.robot_views(r), topics.STREAM)
            for r in robots.tolist()
        ]
        executor = EventsExecutor()
        for node in [*nodes, world]:
            executor.add_node(node)
        while min(p.get_subscription_count() for p in views) == 0:
            executor.spin_once(timeout_sec=0.1)
        for node in nodes:
            services = [service.srv_name for service in node.services]
            assert not [name for name in services if "parameter" in name]
            assert node.get_parameter("use_sim_time").value is False
            assert [s.topic_name for s in node.subscriptions] == [topics.robot_views(node.robot)]
        for publisher, raw in zip(views, wire.robot_views_to_raw(robots, part), strict=True):
            publisher.publish(raw)
        for _ in range(600):
            if len(answers) == 3:
                break
            executor.spin_once(timeout_sec=0.05)
        assert calls == [robots.tolist()]
        expected = controller.step(part, params)
        for k, robot in enumerate(robots.tolist()):
            got = answers[robot].cmd_vel.linear
            assert (got.x, got.y) == tuple(expected.command[k])
            assert answers[robot].tick == view.tick
        for publisher, raw in zip(views, wire.robot_views_to_raw(robots, part), strict=True):
            publisher.publish(raw)
        for _ in range(20):
            executor.spin_once(timeout_sec=0.05)
        pending.flush()
        assert calls == [robots.tolist()], "copies of an answered tick are dropped unread"
        executor.shutdown()
    finally:
        rclpy.try_shutdown()
