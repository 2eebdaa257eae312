"""`swarm-launch`: start a whole distributed run as separate OS processes and wait for its end.

World, N robot processes (nodes robots_0, robots_1, ...), the evaluator and (with --bag) the
recorder, each a ROS 2 executable with one params file, in a DDS domain of the run's own
(checked free of other swarms first). Progress (simulated time, real-time factor, live
robots) goes to stderr, each process's log to --log-dir, and the evaluator's result JSON to
stdout. Every process dies with the launcher, even when it is SIGKILLed.

A process that dies during the run is named on stderr. A robots process: the world fails
its robots (process_lost) and the run goes on. The recorder: the run goes on and its bag
needs swarm-bag-recover. The evaluator: it is restarted and resumes from the next ground
truth. The world: the run is lost.

Exit codes: 0 the run completed; 3 it completed (result written) but a process died during
it; 1 the run was lost (the world died, or no result); 2 bad arguments or a busy
--domain-id; 130 / 143 stopped by Ctrl-C / SIGTERM (every process stopped first).
"""

from __future__ import annotations

import argparse
import ctypes
import json
import os
import secrets
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from pathlib import Path

from swarm_eval import config
from swarm_eval.bags.recorder_node import OPTIONS as RECORDER_OPTIONS
from swarm_eval.bags.recorder_node import RecorderOptions
from swarm_eval.config import ArgumentParser, add_trial_arguments, trial_overrides
from swarm_eval.ros.evaluator_node import OPTIONS as EVALUATOR_OPTIONS
from swarm_eval.ros.evaluator_node import EvaluatorOptions
from swarm_robot import ros_params, topics
from swarm_robot.params import SCHEMA as CONTROLLER_SCHEMA
from swarm_robot.robots_node import OPTIONS as ROBOTS_OPTIONS
from swarm_robot.robots_node import RobotsOptions
from swarm_robot.schema import ConfigError, Key, dump_yaml, load_yaml
from swarm_world.scenario import SCHEMA as SCENARIO_SCHEMA
from swarm_world.scenario import Scenario
from swarm_world.world_node import OPTIONS as WORLD_OPTIONS
from swarm_world.world_node import WorldOptions

WORLDS = ("world", "ideal_world")
DOMAINS = range(0, 102)
"""ROS_DOMAIN_IDs allowed: 0..101, the range the ROS 2 docs give as safe on Linux (higher ids
reach the ephemeral ports)."""
DISCOVERY_WINDOW = 2.0
"""s the launcher listens on a domain for another swarm before it uses the domain."""
TRIES = 5
"""Domains the launcher tries before it gives up choosing one."""
SWARM_TOPICS = (topics.GROUND_TRUTH, topics.JOIN)
"""Topics whose presence shows that a swarm runs on a domain."""
RESTARTS = 3
"""How often a dead evaluator is restarted."""
PENDING = 20
"""Callbacks the launcher's node takes at most per look (the newest /clock, failure events)."""
LOST = 3
"""Exit code: the run completed, but a process died during it."""
PR_SET_PDEATHSIG = 1
_LIBC = ctypes.CDLL(None, use_errno=True)


def _dies_with(parent: int) -> Callable[[], None]:
    """A preexec_fn: the child gets SIGTERM when `parent` dies (Linux prctl)."""

    def preexec() -> None:
        _LIBC.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
        if os.getppid() != parent:
            os._exit(1)

    return preexec


class Death(Enum):
    """What the death of a process before the end means for the run."""

    FATAL = "the run is lost"
    LOST = "the run goes on without it"
    RESTART = "it is started again"


@dataclass
class Process:
    """One process of the run; `note` says what losing it costs (Death.LOST)."""

    name: str
    argv: list[str]
    log: Path
    on_death: Death = Death.FATAL
    note: str = ""
    popen: subprocess.Popen | None = None
    starts: int = 0
    extra_env: dict[str, str] = field(default_factory=dict)

    def start(self, env: dict[str, str]) -> None:
        with self.log.open("a" if self.starts else "w") as log:
            self.popen = subprocess.Popen(
                self.argv,
                stdout=log,
                stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL,
                env={**env, **self.extra_env},
                start_new_session=True,
                preexec_fn=_dies_with(os.getpid()),
            )
        self.starts += 1

    def poll(self) -> int | None:
        return self.popen.poll()

    def stop(self, sig: int = signal.SIGINT) -> None:
        if self.popen.poll() is None:
            self.popen.send_signal(sig)


def domain_id(text: str) -> int:
    """An allowed ROS_DOMAIN_ID (argparse type)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value not in DOMAINS:
        raise argparse.ArgumentTypeError(
            f"{value} not allowed; must be {DOMAINS.start}..{DOMAINS.stop - 1} "
            "(the ROS_DOMAIN_IDs safe on Linux)"
        )
    return value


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
    ap.add_argument(
        "--domain-id",
        type=domain_id,
        help="ROS_DOMAIN_ID, 0..101 (default: a free one of the run's own)",
    )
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
    "run": "swarm-launch gives each run its own token",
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


def prepare(args: argparse.Namespace, shared: dict) -> tuple[Path, Path, Path]:
    """The run's log directory, result file (removed if there) and params file, written with
    `shared` and the run's own token (`run`: the evaluator stops only the world of its run)."""
    log_dir = Path(args.log_dir or tempfile.mkdtemp(prefix="swarm-launch-"))
    log_dir.mkdir(parents=True, exist_ok=True)
    result = Path(args.result or log_dir / "result.json")
    result.unlink(missing_ok=True)
    params = log_dir / "params.yaml"
    ros = {name: ros_params.to_ros(parameter_key(name), v) for name, v in shared.items()}
    ros["run"] = secrets.token_hex(6)
    params.write_text(dump_yaml({"/**": {"ros__parameters": ros}}))
    return log_dir, result, params


def plan(
    args: argparse.Namespace, shared: dict, params_path: Path, log_dir: Path, result: Path
) -> list[Process]:
    """The processes of the run, in start order (the recorder right after the world)."""
    robots, leaders = int(shared.get("robots", 400)), int(shared.get("leaders", 5))
    ros = ["--ros-args", "--params-file", str(params_path)]
    mode = "realtime" if args.realtime else "lockstep"
    procs = [Process("world", [args.world, *ros, "-p", f"mode:={mode}"], log_dir / "world.log")]
    if args.bag:
        argv = ["recorder", *ros, "-p", "use_sim_time:=true", "-p", f"bag:={args.bag}"]
        note = f"the bag is incomplete: swarm-bag-recover {args.bag} restores its complete chunks"
        procs.append(Process("recorder", argv, log_dir / "recorder.log", Death.LOST, note))
    bounds = [round(k * robots / args.processes) for k in range(args.processes + 1)]
    for k in range(args.processes):
        first, count = bounds[k], bounds[k + 1] - bounds[k]
        if count:
            own = {"first_id": first, "count": count, "leaders": leaders, "mode": args.mode}
            params = [f for key, v in own.items() for f in ("-p", f"{key}:={v}")]
            argv = ["robots", *ros, "-r", f"__node:=robots_{k}", *params]
            note = "the world fails its robots (process_lost) once it has been silent"
            log = log_dir / f"robots_{k}.log"
            procs.append(Process(f"robots_{k}", argv, log, Death.LOST, note))
    argv = ["evaluator", *ros, "-p", f"result_path:={result}"]
    procs.append(Process("evaluator", argv, log_dir / "evaluator.log", Death.RESTART))
    return procs


class Monitor:
    """The launcher's node in the run's domain: whether another swarm runs there, the ROS
    graph, and progress (simulated time and live robots from /clock and /swarm/failures,
    once every 2 s)."""

    def __init__(self, domain: int, robots: int) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
        from rosgraph_msgs.msg import Clock

        from swarm_msgs.msg import FailureEvent

        self.domain = domain
        self.context = Context()
        rclpy.init(
            context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO
        )
        self.node = Node("swarm_launch", context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.robots, self.alive, self.sim = robots, robots, 0.0
        self.node.create_subscription(Clock, "/clock", self.on_clock, topics.reliable(1))
        self.node.create_subscription(
            FailureEvent, topics.FAILURES, self.on_failure, topics.latched()
        )
        self.last, self.last_sim = time.monotonic(), 0.0
        self.taken = 0

    def on_clock(self, msg) -> None:
        self.sim = msg.clock.sec + msg.clock.nanosec * 1e-9
        self.taken += 1

    def on_failure(self, msg) -> None:
        self.alive -= len(msg.ids)
        self.taken += 1

    def swarm_seen(self, window: float) -> str | None:
        """A topic of another swarm seen on the domain within `window` s, or None."""
        deadline = time.monotonic() + window
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.1)
            names = {name for name, _ in self.node.get_topic_names_and_types()}
            seen = [topic for topic in SWARM_TOPICS if topic in names]
            if seen:
                return seen[0]
        return None

    def wait_for_subscriber(self, proc: Process, topic: str, timeout: float) -> None:
        """Until `topic` has a subscriber in the graph (or `proc` died, or `timeout` s)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and proc.poll() is None:
            if self.node.count_subscribers(topic) > 0:
                return
            self.spin(0.1)
        print(
            f"swarm-launch: {proc.name} not ready after {timeout} s; see {proc.log}",
            file=sys.stderr,
        )

    def spin(self, seconds: float) -> None:
        """Wait `seconds`, then take what came meanwhile: the newest /clock (a lockstep world
        publishes hundreds a second; taking each one cost the launcher 4 % of a core) and the
        failure events, until a look takes nothing (each look builds a wait set); print
        progress every 2 s."""
        time.sleep(seconds)
        for _ in range(PENDING):
            taken = self.taken
            self.executor.spin_once(timeout_sec=0.0)
            if self.taken == taken:
                break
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
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def candidate_domains(given: int | None) -> list[int]:
    """The domain given, or TRIES of the launcher's own (from its pid, never 0)."""
    if given is not None:
        return [given]
    first = os.getpid() % (DOMAINS.stop - 1)
    return [1 + (first + k) % (DOMAINS.stop - 1) for k in range(TRIES)]


def free_domain(candidates: list[int], robots: int) -> Monitor | None:
    """A Monitor on the first of `candidates` where no other swarm is seen, or None."""
    for domain in candidates:
        monitor = Monitor(domain, robots)
        seen = monitor.swarm_seen(DISCOVERY_WINDOW)
        if seen is None:
            return monitor
        print(f"swarm-launch: domain {domain} is in use by another swarm ({seen})", file=sys.stderr)
        monitor.close()
    return None


def stop_all(procs: list[Process], grace: float = 10.0) -> None:
    started = [proc for proc in procs if proc.popen is not None]
    for proc in started:
        proc.stop(signal.SIGINT)
    deadline = time.monotonic() + grace
    for proc in started:
        try:
            proc.popen.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            proc.stop(signal.SIGKILL)
            proc.popen.wait()


def exited(code: int) -> str:
    """How a process ended, in words."""
    killed = f" ({signal.Signals(-code).name})" if code < 0 else ""
    return f"exited with code {code}{killed}"


def supervise(
    procs: list[Process], monitor: Monitor, env: dict[str, str], grace: float = 15.0
) -> int:
    """Until the evaluator has reported: 0, or LOST if a process died on the way (each named
    on stderr); 1 once the run is lost. The world ends by itself (code 0) once the evaluator
    has reported, so that is no failure."""
    running, lost = list(procs), False
    world_done: float | None = None
    while True:
        monitor.spin(0.2)
        for proc in [p for p in running if p.poll() is not None]:
            code = proc.poll()
            if proc.name == "evaluator" and code == 0:
                return LOST if lost else 0
            running.remove(proc)
            if proc.name == "world" and code == 0:
                world_done = time.monotonic()
                continue
            say = f"swarm-launch: {proc.name} {exited(code)} before the end; see {proc.log}"
            if proc.on_death is Death.RESTART and proc.starts <= RESTARTS and not world_done:
                print(
                    f"{say}; restarting it (it resumes from the next ground truth)", file=sys.stderr
                )
                proc.start(env)
                running.append(proc)
            elif proc.on_death is Death.LOST:
                print(f"{say}; the run goes on ({proc.note})", file=sys.stderr)
            else:
                print(say, file=sys.stderr)
                return 1
            lost = True
        if world_done and time.monotonic() - world_done > grace:
            print(
                "swarm-launch: the world stopped but the evaluator did not report", file=sys.stderr
            )
            return 1


class Stopped(Exception):
    """The launcher got SIGINT or SIGTERM."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _stop(signum: int, _frame) -> None:
    raise Stopped(signum)


def run(args: argparse.Namespace, shared: dict) -> int:
    """Start the run's processes in a free domain and supervise them to the end."""
    log_dir, result, params_path = prepare(args, shared)
    procs = plan(args, shared, params_path, log_dir, result)
    missing = [p.argv[0] for p in procs if shutil.which(p.argv[0]) is None]
    if missing:
        print(
            f"swarm-launch: executables not found: {', '.join(missing)} (source env.sh)",
            file=sys.stderr,
        )
        return 2
    monitor = free_domain(candidate_domains(args.domain_id), int(shared.get("robots", 400)))
    if monitor is None:
        where = "choose another --domain-id" if args.domain_id is not None else "no free domain"
        print(f"swarm-launch: {where}; nothing started", file=sys.stderr)
        return 2 if args.domain_id is not None else 1
    env = {**os.environ, "ROS_DOMAIN_ID": str(monitor.domain)}
    print(
        f"swarm-launch: domain {monitor.domain}, {len(procs)} processes, logs in {log_dir}",
        file=sys.stderr,
    )
    code = 1
    try:
        for proc in procs:
            proc.start(env)
            if proc.name == "recorder":
                monitor.wait_for_subscriber(proc, topics.GROUND_TRUTH, 60.0)
        code = supervise(procs, monitor, env)
    except Stopped as stop:
        print(f"swarm-launch: {stop}; stopping every process", file=sys.stderr)
        code = 128 + stop.signum
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
        stop_all(procs)
        monitor.close()
    if result.exists():
        summary = json.loads(result.read_text())
        print(json.dumps({k: v for k, v in summary.items() if k not in ("ids", "x", "y")}))
    elif code in (0, LOST):
        print("swarm-launch: the evaluator wrote no result", file=sys.stderr)
        code = 1
    return code


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        shared = shared_parameters(args)
    except ConfigError as error:
        print(f"swarm-launch: {error}", file=sys.stderr)
        return 2
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, _stop)
    try:
        return run(args, shared)
    except Stopped as stop:
        print(f"swarm-launch: {stop}; nothing started", file=sys.stderr)
        return 128 + stop.signum


if __name__ == "__main__":
    sys.exit(main())
