"""Faults as users meet them: through swarm-launch, with real processes over real DDS.

Killed robots processes, recorder and evaluator; Ctrl-C, SIGTERM and SIGKILL of the launcher
itself; bad and busy domains, a second world and a second robots process of one name.
"""

from __future__ import annotations

import json
import signal
import subprocess
import time
from pathlib import Path

import psutil
import pytest
from builtin_interfaces.msg import Time
from processes import ros_env, start, stop, wait_for_line
from test_bag import module_domain
from test_system import headless

from swarm_eval.ros import launch

pytestmark = pytest.mark.timeout(400)

TRIAL = {"robots": 40, "leaders": 3, "max_time": 60.0}
"""A short run that disconnects before max_time (the headless engine's `headless(**TRIAL)`)."""
TRIAL_ARGS = ("--robots", "40", "--leaders", "3", "--max-time", "60")
LONG_TRIAL = {"strategy": "stretch", "robots": 100, "leaders": 3, "max_time": 150.0}
"""A run that lasts while other processes try its domain: 7,627 ticks (strategy All's 2,847
ended before the probes did at a fast moment of this machine)."""
LONG_TRIAL_ARGS = ("--strategy", "stretch", "--robots", "100", "--leaders", "3")
LONG_TRIAL_ARGS += ("--max-time", "150")
PATIENT = ("--set", "step_timeout=10.0", "--set", "robot_timeout=20.0")
"""Lockstep timeouts no loaded 2-core machine reaches: no answer is lost, the run is the
headless one (with the default 2 s a process starved while another starts loses answers)."""
FAST_TIMEOUTS = ("--set", "robot_timeout=2.0", "--set", "step_timeout=0.5")


class Launch:
    """swarm-launch running in the background, its output in files."""

    def __init__(self, log_dir: Path, domain: int, *args: str) -> None:
        self.log_dir = log_dir
        log_dir.mkdir(parents=True, exist_ok=True)
        self.out, self.err = log_dir / "launch.out", log_dir / "launch.err"
        argv = ["swarm-launch", "--log-dir", str(log_dir), "--domain-id", str(domain), *args]
        with self.out.open("w") as out, self.err.open("w") as err:
            self.popen = subprocess.Popen(argv, stdout=out, stderr=err, stdin=subprocess.DEVNULL)

    def wait_running(self, timeout: float = 180) -> None:
        """Until the world ticks."""
        wait_for_line(self.log_dir / "world.log", "all robots hosted; running", timeout)

    def children(self) -> list[psutil.Process]:
        return psutil.Process(self.popen.pid).children()

    def child(self, name: str) -> psutil.Process:
        """The process swarm-launch calls `name` (robots_<k>: the node of that name)."""
        for proc in self.children():
            argv = proc.cmdline()
            if f"__node:={name}" in argv or (argv[1:2] and argv[1].endswith(f"/{name}")):
                return proc
        raise AssertionError(f"no {name} among {[p.cmdline()[1:2] for p in self.children()]}")

    def finish(self, timeout: float = 300) -> tuple[int, str, str]:
        """Exit code, stdout and stderr once the launcher has exited."""
        code = self.popen.wait(timeout=timeout)
        return code, self.out.read_text(), self.err.read_text()

    def kill(self) -> None:
        """The launcher and whatever it left running (nothing, unless a test failed)."""
        children = self.children() if self.popen.poll() is None else []
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait()
        for child in children:
            try:
                child.kill()
            except psutil.NoSuchProcess:
                pass

    def logs(self) -> str:
        logs = sorted(self.log_dir.glob("*.log"))
        return "".join(f"\n--- {log.name}\n{log.read_text()[-2000:]}" for log in logs)


def result_of(run: Launch) -> dict:
    return json.loads((run.log_dir / "result.json").read_text())


def assert_headless(outcome: dict, trial: dict = TRIAL) -> None:
    """The run's result is the headless engine's for `trial`."""
    reference, _ = headless(**trial)
    assert outcome["disconnected"] and outcome["steps"] == reference["steps"]
    assert outcome["steiner_length"] == pytest.approx(reference["steiner_length"], abs=1e-9)


def test_a_lost_robots_process_and_recorder_are_named_and_the_run_completes(
    tmp_path, ros_domain_id
):
    bag = tmp_path / "bag"
    run = Launch(tmp_path / "logs", ros_domain_id, *TRIAL_ARGS, *FAST_TIMEOUTS, "--bag", str(bag))
    try:
        run.wait_running()
        recorder, robots = run.child("recorder"), run.child("robots_1")
        recorder.kill()
        robots.kill()
        code, out, err = run.finish()
    finally:
        run.kill()
    assert code == launch.LOST == 3, err + run.logs()
    assert "robots_1 exited with code -9 (SIGKILL) before the end" in err
    assert "the run goes on (the world fails its robots (process_lost)" in err
    assert "recorder exited with code -9 (SIGKILL) before the end" in err
    assert f"swarm-bag-recover {bag} restores its complete chunks" in err
    world_log = (run.log_dir / "world.log").read_text()
    assert "robot process robots_1 silent" in world_log
    assert "20 robots fail (process_lost)" in world_log
    outcome = result_of(run)
    assert json.loads(out.splitlines()[-1])["steps"] == outcome["steps"]
    assert outcome["alive"] <= 20 and set(outcome["ids"]).isdisjoint(range(20, 40))


def test_a_killed_evaluator_is_restarted_and_reports_the_same_tick(tmp_path, ros_domain_id):
    run = Launch(tmp_path / "logs", ros_domain_id, *TRIAL_ARGS, *PATIENT)
    try:
        run.wait_running()
        time.sleep(2.0)  # a few ticks evaluated before the kill
        run.child("evaluator").kill()
        code, _, err = run.finish()
    finally:
        run.kill()
    assert code == launch.LOST, err + run.logs()
    assert "evaluator exited with code -9 (SIGKILL) before the end" in err
    assert "restarting it (it resumes from the next ground truth)" in err
    assert_headless(result_of(run))


@pytest.mark.parametrize(
    "sig, expected",
    [(signal.SIGINT, 130), (signal.SIGTERM, 143), (signal.SIGKILL, -9)],
    ids=["SIGINT", "SIGTERM", "SIGKILL"],
)
def test_a_stopped_launcher_stops_every_process(tmp_path, ros_domain_id, sig, expected):
    run = Launch(tmp_path / "logs", ros_domain_id, "--robots", "20", "--max-time", "600")
    try:
        run.wait_running()
        children = run.children()
        assert len(children) == 4, [c.cmdline() for c in children]
        run.popen.send_signal(sig)
        code, _, err = run.finish(timeout=60)
        _, alive = psutil.wait_procs(children, timeout=20)
    finally:
        run.kill()
    assert not alive, f"still running after the launcher's {sig.name}: {alive}"
    assert code == expected, err
    if sig != signal.SIGKILL:
        assert f"{sig.name}; stopping every process" in err
        assert "Traceback" not in err + run.logs()


@pytest.mark.parametrize("value", ["-1", "102", "300", "x"])
def test_bad_domain_ids_exit_2_in_one_line(value):
    done = subprocess.run(
        ["swarm-launch", "--domain-id", value], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    assert len(done.stderr.strip().splitlines()) == 1 and "--domain-id" in done.stderr
    assert all(d in launch.DOMAINS and d != 0 for d in launch.candidate_domains(None))


def foreign_report(domain: int) -> launch.Monitor:
    """A node on `domain` that has told the world there, once matched, that run 'other'
    disconnected (latched, as an evaluator reports)."""
    from swarm_msgs.msg import DisconnectionReport
    from swarm_robot import topics

    node = launch.Monitor(domain, robots=0)
    report = node.node.create_publisher(
        DisconnectionReport, topics.DISCONNECTION, topics.latched(1)
    )
    deadline = time.monotonic() + 60
    while report.get_subscription_count() == 0 and time.monotonic() < deadline:
        node.spin(0.1)
    report.publish(DisconnectionReport(disconnected=True, run="other"))
    node.spin(0.5)
    return node


def test_a_second_swarm_on_a_domain_is_refused(tmp_path, ros_domain_id):
    """A second swarm-launch, world or robots process of one name on a run's domain refuses;
    an evaluator of another run ignores it, the world ignores a report of another run; the
    run ends as it would alone."""
    domain, other = ros_domain_id, module_domain(ros_domain_id, 41)
    run = Launch(tmp_path / "a", domain, *LONG_TRIAL_ARGS, *PATIENT)
    procs = []
    try:
        run.wait_running()
        env = ros_env(domain)
        hand = tmp_path / "hand"
        hand.mkdir()
        common = ["-p", "robots:=40", "-p", "leaders:=3"]
        procs = [
            start("world", ["world", "--ros-args", *common], hand, env),
            start("robots", ["robots", "--ros-args", "-r", "__node:=robots_0", *common], hand, env),
            start("evaluator", ["evaluator", "--ros-args", "-p", "run:=other"], hand, env),
        ]
        assert procs[0].wait(timeout=120) == 1
        assert procs[1].wait(timeout=120) == 1
        monitor = launch.free_domain([domain, other], robots=40)
        assert monitor is not None and monitor.domain == other
        monitor.close()
        foreign = foreign_report(domain)
        second = subprocess.run(
            ["swarm-launch", "--domain-id", str(domain), "--log-dir", str(tmp_path / "b")],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert second.returncode == 2, second.stderr
        assert f"domain {domain} is in use by another swarm" in second.stderr
        assert not (tmp_path / "b" / "world.log").exists(), "nothing started"
        code, _, err = run.finish()
        foreign.close()
    finally:
        run.kill()
        stop(procs)
    assert code == 0, err + run.logs()
    assert_headless(result_of(run), LONG_TRIAL)
    assert "disconnection report of run 'other' ignored" in (run.log_dir / "world.log").read_text()
    world_log = (hand / "world.log").read_text()
    assert "another world publishes /swarm/ground_truth on this domain; refusing" in world_log
    robots_log = (hand / "robots.log").read_text()
    assert "another robots process already announced the name robots_0 on /swarm/join" in robots_log
    assert "ground truth of another run" in (hand / "evaluator.log").read_text()


def test_every_robots_process_has_its_own_node_name(tmp_path, ros_domain_id):
    run = Launch(tmp_path / "logs", ros_domain_id, "--robots", "30", "--processes", "3")
    try:
        run.wait_running()
        monitor = launch.Monitor(ros_domain_id, robots=30)
        deadline = time.monotonic() + 30
        names: list[str] = []
        while time.monotonic() < deadline and not {"robots_0", "robots_1", "robots_2"} <= set(
            names
        ):
            monitor.spin(0.2)
            names = monitor.node.get_node_names()
        monitor.close()
    finally:
        run.kill()
    robots = sorted(n for n in names if n.startswith("robots"))
    assert robots == ["robots_0", "robots_1", "robots_2"], names


def test_help_documents_the_exit_codes():
    done = subprocess.run(["swarm-launch", "--help"], capture_output=True, text=True, timeout=60)
    text = " ".join(done.stdout.split())
    assert done.returncode == 0
    for code in ("0 the run completed", "3 it completed (result written) but a process died"):
        assert code in text
    assert "130 / 143 stopped by Ctrl-C / SIGTERM" in text


def test_progress_follows_the_newest_clock_and_the_failures(rclpy_context, ros_domain_id):
    """The launcher's progress line reads the simulated time of the world's newest /clock and
    counts the failed robots, however many clocks arrived since its last look."""
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from swarm_msgs.msg import FailureEvent
    from swarm_robot import topics

    monitor = launch.Monitor(ros_domain_id, robots=10)
    world = Node("fake_world", context=rclpy_context)
    try:
        clock = world.create_publisher(Clock, "/clock", topics.reliable(10))
        failures = world.create_publisher(FailureEvent, topics.FAILURES, topics.latched())
        deadline = time.monotonic() + 20
        while (clock.get_subscription_count() == 0 or failures.get_subscription_count() == 0) and (
            time.monotonic() < deadline
        ):
            monitor.spin(0.05)
        for tick in range(1, 301):
            clock.publish(Clock(clock=Time(sec=tick // 60, nanosec=tick % 60 * 16_666_667)))
        failures.publish(FailureEvent(tick=300, reason="random", ids=[4, 7, 9]))
        while (monitor.sim < 5.0 or monitor.alive == 10) and time.monotonic() < deadline:
            monitor.spin(0.05)
        assert monitor.sim == 5.0
        assert monitor.alive == 7
    finally:
        world.destroy_node()
        monitor.close()
