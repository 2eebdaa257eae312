"""`ros2 run swarm_eval evaluator`: watches ground truth and reports the disconnection.

It checks every tick after warm-up with the same evaluation code as the headless engine
(swarm_eval.scoring.evaluation), publishes a DisconnectionReport (which tells the world to stop) and
writes the result JSON, with the same fields as `swarm-sim` plus the final positions. A run
that reaches max_time connected is reported with disconnected = false. Restarted in the middle
of a run, it simply resumes from the next ground truth it receives.

It evaluates one run: the one whose token (`run`, GroundTruth.run) it is given, or else the
first one it hears. Ground truth of another run (a second world on the domain) is ignored
with a warning, and its report carries the token, so it stops only the world of its run.
"""

from __future__ import annotations

import json
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import rclpy
from geometry_msgs.msg import Point
from rclpy.experimental import EventsExecutor
from rclpy.node import Node

from swarm_eval.config import output_file
from swarm_eval.scoring.evaluation import Evaluator, Outcome, trial_result
from swarm_msgs.msg import DisconnectionReport, GroundTruth
from swarm_robot import ros_params, topics, wire
from swarm_robot.drops import Drops
from swarm_robot.schema import ConfigError, Limit, Relation, Schema
from swarm_world.scenario import SCHEMA as SCENARIO_SCHEMA
from swarm_world.scenario import Scenario

SCENARIO_KEYS = ("strategy", "seed", "failure_rate", "warmup_ticks", "max_time", "tick_rate")
"""The Scenario keys the evaluator reads (the rest comes with the ground truth)."""


@dataclass(frozen=True)
class EvaluatorOptions:
    """The evaluator's own parameters; see OPTIONS."""

    result_path: str = ""
    run: str = ""

    def __post_init__(self) -> None:
        OPTIONS.validate(self)


def _writable(o: EvaluatorOptions) -> str | None:
    if not o.result_path:
        return None
    try:
        output_file("result_path", o.result_path)
    except ConfigError as error:
        return f"a writable file path ({error.problem})"
    return None


OPTIONS = Schema(
    EvaluatorOptions,
    {
        "result_path": Limit("result JSON file written at the end (empty: none)"),
        "run": Limit("token of the run to evaluate (empty: the first one heard)"),
    },
    (Relation("result_path", _writable),),
)


class EvaluatorNode(Node):
    def __init__(self) -> None:
        super().__init__("evaluator")
        values = ros_params.declare(self, SCENARIO_SCHEMA, names=SCENARIO_KEYS)
        self.scenario = Scenario.from_dict(values)
        options = EvaluatorOptions(**ros_params.declare(self, OPTIONS))
        self.result_path, self.run = options.result_path, options.run
        self.evaluator: Evaluator | None = None
        self.outcome: Outcome | None = None
        self.final: GroundTruth | None = None
        self.first_tick: int | None = None
        self.started = 0.0
        self.drops = Drops(self)
        self.report = self.create_publisher(
            DisconnectionReport, topics.DISCONNECTION, topics.latched(1)
        )
        self.create_subscription(GroundTruth, topics.GROUND_TRUTH, self.on_truth, topics.TRUTH)
        self.get_logger().info(
            f"evaluator: watching {topics.GROUND_TRUTH}; result -> "
            f"{self.result_path or '(no file)'}"
        )

    def on_truth(self, msg: GroundTruth) -> None:
        if self.outcome is not None or not self.of_this_run(msg.run):
            return
        topic = topics.GROUND_TRUTH
        decoded = self.drops.decode(
            "GroundTruth", lambda: topic, lambda: wire.truth_from_msg(msg), topic
        )
        if decoded is None:
            return
        ids, positions, leaders = decoded
        if self.evaluator is None:
            self.evaluator = Evaluator(msg.robots, msg.radio_range, msg.robot_radius)
            self.first_tick = msg.tick
            self.started = time.monotonic()
        s = self.scenario
        if msg.tick >= s.warmup_ticks:
            self.outcome = self.evaluator.observe(msg.tick, msg.time, ids, positions, leaders)
        if self.outcome is None and msg.time >= s.max_time:
            self.outcome = self.evaluator.still_connected(
                msg.tick, msg.time, ids, positions, leaders
            )
        if self.outcome is not None:
            self.final = msg
            self.finish()

    def of_this_run(self, run: str) -> bool:
        """Whether ground truth of run `run` is evaluated here (the first run heard if no
        token was given); another run's is ignored with a warning."""
        if not self.run:
            self.run = run
            self.get_logger().info(f"evaluating run {run}")
        if run != self.run:
            self.get_logger().warning(
                f"ground truth of another run ({run}) ignored: a second world on this domain? "
                f"(evaluating run {self.run})",
                throttle_duration_sec=5.0,
            )
        return run == self.run

    def finish(self) -> None:
        out, msg, s = self.outcome, self.final, self.scenario
        report = DisconnectionReport(
            tick=out.tick,
            time=out.t_disconnect,
            disconnected=out.disconnected,
            leaders_split_tick=out.leaders_split_tick,
            robots=msg.robots,
            alive=out.alive,
            components=out.components,
            steiner_length=out.steiner_length,
            ratio_alive=out.ratio_alive,
            ratio_all=out.ratio_all,
            strategy=s.strategy,
            seed=s.seed,
            failure_rate=s.failure_rate,
            run=self.run,
        )
        report.header.stamp = msg.header.stamp
        report.leader_positions = [Point(x=x, y=y) for x, y in out.leader_positions]
        self.report.publish(report)
        result = self.result(out, msg)
        if self.result_path:
            Path(self.result_path).write_text(json.dumps(result) + "\n")
        self.get_logger().info(
            f"{'disconnected' if out.disconnected else 'still connected'} at tick {out.tick} "
            f"(t = {out.t_disconnect:.2f} s): alive {out.alive}, Steiner length "
            f"{out.steiner_length:.3f} m, ratio_alive {out.ratio_alive:.4f}, "
            f"ratio_all {out.ratio_all:.4f}"
        )

    def result(self, out: Outcome, msg: GroundTruth) -> dict:
        """The `swarm-sim` fields, and the live robots' final positions."""
        wall = time.monotonic() - self.started
        ticks = out.tick - (self.first_tick or 0)
        result = trial_result(self.scenario, msg.robots, len(msg.leader_ids), out, wall, ticks)
        return {**asdict(result), "ids": list(msg.ids), "x": list(msg.x), "y": list(msg.y)}


def main(argv: list[str] | None = None) -> int:
    node = ros_params.start_node("evaluator", argv, EvaluatorNode)
    if node is None:
        return 2
    with ros_params.spinning(node, executor=EventsExecutor()) as executor:
        while rclpy.ok() and node.outcome is None:
            executor.spin_once(timeout_sec=0.5)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.05)
    return 0


if __name__ == "__main__":
    sys.exit(main())
