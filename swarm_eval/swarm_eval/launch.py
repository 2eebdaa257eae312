"""`swarm-launch`: start a whole distributed run as separate OS processes and wait for its end.

World, N robot processes, the evaluator and (with --bag) the recorder, each a ROS 2
executable with one params file, in a DDS domain of the run's own. Progress (simulated time,
real-time factor, live robots) goes to stderr, each process's log to --log-dir, and the
evaluator's result JSON to stdout. Ctrl-C stops every process cleanly. The exit code is the
evaluator's; 1 if another process died before the end, 2 for bad arguments.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from swarm_eval import config
from swarm_eval.config import ArgumentParser, add_trial_arguments, trial_overrides
from swarm_eval.evaluator_node import OPTIONS as EVALUATOR_OPTIONS
from swarm_eval.evaluator_node import EvaluatorOptions
from swarm_eval.recorder_node import OPTIONS as RECORDER_OPTIONS
from swarm_eval.recorder_node import RecorderOptions
from swarm_robot import ros_params
from swarm_robot.params import SCHEMA as CONTROLLER_SCHEMA
from swarm_robot.robots_node import OPTIONS as ROBOTS_OPTIONS
from swarm_robot.robots_node import RobotsOptions
from swarm_robot.schema import ConfigError, Key, dump_yaml, load_yaml
from swarm_world.scenario import SCHEMA as SCENARIO_SCHEMA
from swarm_world.scenario import Scenario
from swarm_world.world_node import OPTIONS as WORLD_OPTIONS
from swarm_world.world_node import WorldOptions

WORLDS = ("world", "ideal_world")


@dataclass
class Process:
    name: str
    argv: list[str]
    log: Path
    popen: subprocess.Popen | None = None
    essential: bool = True
    extra_env: dict[str, str] = field(default_factory=dict)

    def start(self, env: dict[str, str]) -> None:
        with self.log.open("w") as log:
            self.popen = subprocess.Popen(
                self.argv,
                stdout=log,
                stderr=subprocess.STDOUT,
                env={**env, **self.extra_env},
                start_new_session=True,
            )

    def poll(self) -> int | None:
        return self.popen.poll()

    def stop(self, sig: int = signal.SIGINT) -> None:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)


def parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(
        prog="swarm-launch",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--params-file",
        help="ROS 2 params YAML with one '/**' section (default: swarm_eval/config/all.yaml, "
        "the paper's trial; --strategy and the other options override its keys)",
    )
    add_trial_arguments(ap)
    ap.add_argument("--processes", type=int, default=2, help="robot processes (default 2)")
    ap.add_argument("--mode", choices=("batch", "per_robot"), default="batch")
    ap.add_argument("--realtime", action="store_true", help="tick at 60 Hz wall clock")
    ap.add_argument("--world", choices=WORLDS, default="world", help="world executable")
    ap.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID (default: one of the run's own)")
    ap.add_argument("--result", help="result JSON file (default: LOG_DIR/result.json)")
    ap.add_argument("--bag", help="record a rosbag2 (MCAP) bag into this directory")
    ap.add_argument("--log-dir", help="process logs (default: a new temporary directory)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="parameter for every node, e.g. --set weight_tension=4.0 or --set "
        "'leader_params={angles: [0, 3.14]}': any Scenario, controller, world, robots or "
        "recorder key (" + ", ".join(sorted(set(_settable()))) + ")",
    )
    return ap


LAUNCHER_KEYS = {
    "use_sim_time": "swarm-launch sets it",
    "mode": "use --mode (robots) or --realtime (world)",
    "first_id": "use --processes",
    "count": "use --processes",
    "process_name": "use --processes",
    "result_path": "use --result",
    "bag": "use --bag",
}
"""Node parameters that swarm-launch sets itself, and how to change them."""

SCHEMAS = (
    SCENARIO_SCHEMA,
    CONTROLLER_SCHEMA,
    WORLD_OPTIONS,
    ROBOTS_OPTIONS,
    RECORDER_OPTIONS,
    EVALUATOR_OPTIONS,
)
"""Every node's parameters: what a params file and --set may hold."""


def _settable() -> list[str]:
    return [n for schema in SCHEMAS for n in schema.keys if n not in LAUNCHER_KEYS]


def parameter_key(name: str) -> Key:
    """The schema key of a parameter that --set or a params file may give."""
    if name in LAUNCHER_KEYS:
        raise ConfigError(name, f"set by swarm-launch; {LAUNCHER_KEYS[name]}")
    for schema in SCHEMAS:
        if name in schema:
            return schema.keys[name]
    raise ConfigError(
        str(name), f"unknown parameter; allowed: {', '.join(sorted(set(_settable())))}"
    )


def params_file_section(path: str) -> dict:
    """The parameters of the '/**' section of a ROS 2 params file, the only section that
    swarm-launch passes on (to every node)."""
    data = load_yaml(path, "--params-file")
    where = f"{path} must hold '/**: {{ros__parameters: {{key: value}}}}'"
    if not isinstance(data, dict):
        raise ConfigError("--params-file", f"{where}, not a {type(data).__name__}")
    if "/**" not in data:
        hint = " (a trial YAML goes to swarm-sim or swarm-sweep --config)" if data else ""
        raise ConfigError("--params-file", f"{where}{hint}")
    other = sorted(str(k) for k in data if k != "/**")
    if other:
        raise ConfigError("--params-file", f"section {other[0]!r} not supported; {where}")
    section = data["/**"]
    if not isinstance(section, dict) or set(section) != {"ros__parameters"}:
        raise ConfigError("--params-file", where)
    params = section["ros__parameters"] or {}
    if not isinstance(params, dict):
        raise ConfigError("--params-file", where)
    return params


def shared_parameters(args: argparse.Namespace) -> dict:
    """Parameters for every node: the params file's /** section, then the command line;
    each checked and typed by its schema, and all of them together by every node's."""
    path = args.params_file or default_params()
    shared = {}
    for name, value in params_file_section(path).items():
        shared[name] = ros_params.from_ros(parameter_key(name), value)
    shared.update(trial_overrides(args))
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise ConfigError("--set", f"{item!r}: expected KEY=VALUE")
        shared[name] = parameter_key(name).parse(text)
    check_nodes(shared, args)
    if args.processes < 1:
        raise ConfigError("--processes", f"{args.processes} not allowed; must be >= 1")
    return shared


def check_nodes(shared: dict, args: argparse.Namespace) -> None:
    """What every node will make of `shared`, checked before anything starts."""

    def only(schema) -> dict:
        return {k: v for k, v in shared.items() if k in schema}

    scenario = Scenario.from_dict(only(SCENARIO_SCHEMA))
    config.controller_params(
        scenario, {k: v for k, v in only(CONTROLLER_SCHEMA).items() if k not in config.SHARED}
    )
    WorldOptions(**only(WORLD_OPTIONS))
    RobotsOptions(**only(ROBOTS_OPTIONS))
    if args.bag:
        RecorderOptions(**only(RECORDER_OPTIONS), bag=args.bag)
        if Path(args.bag).is_dir() and any(Path(args.bag).iterdir()):
            raise ConfigError("--bag", f"{args.bag} exists and is not empty")
    if args.log_dir:
        config.output_dir("--log-dir", args.log_dir)
    if args.result:
        EvaluatorOptions(result_path=str(config.output_file("--result", args.result)))


def default_params() -> str:
    from ament_index_python.packages import get_package_share_directory

    return str(Path(get_package_share_directory("swarm_eval")) / "config" / "all.yaml")


def plan(
    args: argparse.Namespace, shared: dict, params_path: Path, log_dir: Path, result: Path
) -> list[Process]:
    """The processes of the run, in start order (the recorder right after the world)."""
    robots, leaders = int(shared.get("robots", 400)), int(shared.get("leaders", 5))
    ros = ["--ros-args", "--params-file", str(params_path)]
    sim = [*ros, "-p", "use_sim_time:=true"]
    mode = "realtime" if args.realtime else "lockstep"
    procs = [Process("world", [args.world, *ros, "-p", f"mode:={mode}"], log_dir / "world.log")]
    if args.bag:
        argv = ["recorder", *sim, "-p", f"bag:={args.bag}"]
        procs.append(Process("recorder", argv, log_dir / "recorder.log"))
    bounds = [round(k * robots / args.processes) for k in range(args.processes + 1)]
    for k in range(args.processes):
        first, count = bounds[k], bounds[k + 1] - bounds[k]
        if count:
            own = {
                "first_id": first,
                "count": count,
                "leaders": leaders,
                "mode": args.mode,
                "process_name": f"robots_{k}",
            }
            argv = ["robots", *sim, *(f for key, v in own.items() for f in ("-p", f"{key}:={v}"))]
            procs.append(Process(f"robots_{k}", argv, log_dir / f"robots_{k}.log"))
    argv = ["evaluator", *sim, "-p", f"result_path:={result}"]
    procs.append(Process("evaluator", argv, log_dir / "evaluator.log"))
    return procs


class Progress:
    """Simulated time and live robots from /clock and /swarm/failures, once every 2 s."""

    def __init__(self, robots: int) -> None:
        import rclpy
        from rclpy.node import Node
        from rosgraph_msgs.msg import Clock

        from swarm_msgs.msg import FailureEvent
        from swarm_robot import topics

        rclpy.init()
        self.node = Node("swarm_launch")
        self.robots, self.alive, self.sim = robots, robots, 0.0
        self.node.create_subscription(Clock, "/clock", self.on_clock, topics.reliable(10))
        self.node.create_subscription(
            FailureEvent, topics.FAILURES, self.on_failure, topics.latched()
        )
        self.last, self.last_sim = time.monotonic(), 0.0

    def on_clock(self, msg) -> None:
        self.sim = msg.clock.sec + msg.clock.nanosec * 1e-9

    def on_failure(self, msg) -> None:
        self.alive -= len(msg.ids)

    def spin(self, seconds: float) -> None:
        import rclpy

        rclpy.spin_once(self.node, timeout_sec=seconds)
        now = time.monotonic()
        if now - self.last >= 2.0:
            factor = (self.sim - self.last_sim) / (now - self.last)
            self.last, self.last_sim = now, self.sim
            print(
                f"swarm-launch: t = {self.sim:7.1f} s sim, {factor:5.2f}x real time, "
                f"{self.alive}/{self.robots} robots alive",
                file=sys.stderr,
                flush=True,
            )

    def close(self) -> None:
        import rclpy

        self.node.destroy_node()
        rclpy.try_shutdown()


def wait_for_log(proc: Process, needle: str, timeout: float) -> None:
    """Block until the process logged `needle` (or died, or `timeout` s passed)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if needle in proc.log.read_text():
            return
        time.sleep(0.1)
    print(f"swarm-launch: {proc.name} not ready after {timeout} s; see {proc.log}", file=sys.stderr)


def stop_all(procs: list[Process], grace: float = 10.0) -> None:
    for proc in procs:
        proc.stop(signal.SIGINT)
    deadline = time.monotonic() + grace
    for proc in procs:
        try:
            proc.popen.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.stop(signal.SIGKILL)
            proc.popen.wait()


def supervise(procs: list[Process], progress: Progress, grace: float = 15.0) -> int:
    """Wait for the evaluator's exit code; 1 if another process fails first. The world ends
    by itself (code 0) once the evaluator has reported, so that is no failure."""
    evaluator = next(p for p in procs if p.name == "evaluator")
    world_done: float | None = None
    while True:
        progress.spin(0.2)
        code = evaluator.poll()
        if code is not None:
            return code
        for proc in procs:
            code = proc.poll()
            if code is None or proc is evaluator:
                continue
            if code == 0 and proc.name == "world":
                world_done = world_done or time.monotonic()
                continue
            print(
                f"swarm-launch: {proc.name} exited with code {code} before the end; see {proc.log}",
                file=sys.stderr,
            )
            return 1
        if world_done and time.monotonic() - world_done > grace:
            print(
                "swarm-launch: the world stopped but the evaluator did not report", file=sys.stderr
            )
            return 1


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        shared = shared_parameters(args)
    except ConfigError as error:
        print(f"swarm-launch: {error}", file=sys.stderr)
        return 2
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="swarm-launch-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    result = Path(args.result or log_dir / "result.json")
    result.unlink(missing_ok=True)
    params_path = log_dir / "params.yaml"
    ros = {name: ros_params.to_ros(parameter_key(name), v) for name, v in shared.items()}
    params_path.write_text(dump_yaml({"/**": {"ros__parameters": ros}}))
    missing = [
        p.argv[0]
        for p in plan(args, shared, params_path, log_dir, result)
        if shutil.which(p.argv[0]) is None
    ]
    if missing:
        print(
            f"swarm-launch: executables not found: {', '.join(missing)} (source env.sh)",
            file=sys.stderr,
        )
        return 2
    domain = args.domain_id if args.domain_id is not None else 100 + os.getpid() % 100
    os.environ["ROS_DOMAIN_ID"] = str(domain)
    env = dict(os.environ)
    procs = plan(args, shared, params_path, log_dir, result)
    print(
        f"swarm-launch: domain {domain}, {len(procs)} processes, logs in {log_dir}", file=sys.stderr
    )
    progress = Progress(int(shared.get("robots", 400)))
    for proc in procs:
        proc.start(env)
        if proc.name == "recorder":
            wait_for_log(proc, "recording /swarm/ground_truth", 30.0)
    code = 1
    try:
        code = supervise(procs, progress)
    except KeyboardInterrupt:
        print("swarm-launch: interrupted; stopping every process", file=sys.stderr)
        code = 130
    finally:
        stop_all(procs)
        progress.close()
    if result.exists():
        summary = json.loads(result.read_text())
        print(json.dumps({k: v for k, v in summary.items() if k not in ("ids", "x", "y")}))
    elif code == 0:
        print("swarm-launch: the evaluator wrote no result", file=sys.stderr)
        code = 1
    return code


if __name__ == "__main__":
    sys.exit(main())
