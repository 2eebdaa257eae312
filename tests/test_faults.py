"""Faults made to happen for real: killed processes, noise and loss, bad input, bad config."""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import fields

import numpy as np
import psutil
import pytest
import rclpy
from processes import ros_env, start, stop, wait_for_line
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node

from swarm_eval.config import load_trial
from swarm_eval.experiments import sim
from swarm_eval.experiments.engine import Trial
from swarm_msgs.msg import CommandBatch, GroundTruth, LocalViewBatch
from swarm_robot import controller, topics, wire
from swarm_robot.local_view import Broadcast
from swarm_robot.ros_params import spinning
from swarm_world.sensing.medium import distinct_heard, select

pytestmark = pytest.mark.timeout(300)

FAST_TIMEOUTS = ("-p", "step_timeout:=0.5", "-p", "robot_timeout:=2.0")
PATIENT = ("-p", "step_timeout:=10.0", "-p", "robot_timeout:=20.0")
"""Lockstep timeouts no loaded 2-core machine reaches: no answer is lost, the run is the
headless one (with the default 2 s a process starved while another starts loses answers)."""


def small_run(
    tmp_path,
    env,
    mode: str = "lockstep",
    max_time: float = 60.0,
    timeouts: tuple[str, ...] = FAST_TIMEOUTS,
    robot_leaders: tuple[int, int] = (3, 3),
    warmup_ticks: int = 100,
    silence_timeout: float = 3.0,
):
    """World, two robot processes of 20 robots each (`robot_leaders` their leaders setting,
    exiting after `silence_timeout` s without views) and the evaluator; their Popen objects."""
    common = ["-p", "robots:=40", "-p", "leaders:=3", "-p", f"max_time:={max_time}"]
    common += ["-p", f"warmup_ticks:={warmup_ticks}"]
    result = tmp_path / "result.json"
    procs = {
        "world": start(
            "world",
            ["world", "--ros-args", *common, *timeouts, "-p", f"mode:={mode}"],
            tmp_path,
            env,
        ),
        "evaluator": start(
            "evaluator",
            ["evaluator", "--ros-args", *common, "-p", f"result_path:={result}"],
            tmp_path,
            env,
        ),
    }
    for k, (first, leaders) in enumerate(zip((0, 20), robot_leaders, strict=True)):
        procs[f"robots_{k}"] = start(
            f"robots_{k}",
            [
                "robots",
                "--ros-args",
                "-p",
                f"first_id:={first}",
                "-p",
                "count:=20",
                "-p",
                f"leaders:={leaders}",
                "-p",
                f"process_name:=r{k}",
                "-p",
                f"silence_timeout:={silence_timeout}",
            ],
            tmp_path,
            env,
        )
    return procs, result


@pytest.mark.parametrize("mode", ["lockstep", "realtime"])
def test_killed_robot_process_fails_its_robots_and_the_run_ends(tmp_path, ros_domain_id, mode):
    procs, result = small_run(tmp_path, ros_env(ros_domain_id), mode)
    try:
        wait_for_line(tmp_path / "world.log", "all robots hosted; running", 60)
        time.sleep(3.0)
        procs["robots_1"].send_signal(signal.SIGKILL)
        assert procs["evaluator"].wait(timeout=120) == 0
    finally:
        stop(list(procs.values()))
    world_log = (tmp_path / "world.log").read_text()
    assert "robot process r1 silent" in world_log
    assert "20 robots fail (process_lost)" in world_log
    outcome = json.loads(result.read_text())
    assert outcome["alive"] <= 20
    assert set(outcome["ids"]).isdisjoint(range(20, 40))


def test_restarted_evaluator_resumes_from_ground_truth(tmp_path, ros_domain_id):
    """An evaluator killed early in a run and started again reports the headless run's
    disconnection. The world is held (SIGSTOP) while the new evaluator starts: a fast machine
    would otherwise run past the disconnection (29.6 s simulated) before it subscribes."""
    env = ros_env(ros_domain_id)
    procs, result = small_run(tmp_path, env, timeouts=PATIENT, silence_timeout=30.0)
    try:
        wait_for_line(tmp_path / "world.log", "all robots hosted; running", 60)
        time.sleep(0.5)
        procs["world"].send_signal(signal.SIGSTOP)
        try:
            procs["evaluator"].send_signal(signal.SIGKILL)
            procs["evaluator"].wait()
            procs["evaluator"] = start(
                "evaluator_again",
                ["evaluator", "--ros-args", "-p", "max_time:=60.0", "-p", f"result_path:={result}"],
                tmp_path,
                env,
            )
            wait_for_line(tmp_path / "evaluator_again.log", "evaluator: watching", 60)
        finally:
            procs["world"].send_signal(signal.SIGCONT)
        assert procs["evaluator"].wait(timeout=120) == 0
        assert procs["world"].wait(timeout=30) == 0
    finally:
        stop(list(procs.values()))
    scenario, params = load_trial(None, robots=40, leaders=3, max_time=60.0)
    reference = Trial(scenario, params).run()
    outcome = json.loads(result.read_text())
    assert outcome["steps"] == reference.steps
    assert outcome["steiner_length"] == pytest.approx(reference.steiner_length, abs=1e-9)


def test_robots_exit_cleanly_when_the_world_dies(tmp_path, ros_domain_id):
    procs, _ = small_run(tmp_path, ros_env(ros_domain_id), max_time=300.0)
    try:
        wait_for_line(tmp_path / "world.log", "all robots hosted; running", 60)
        time.sleep(2.0)
        procs["world"].send_signal(signal.SIGKILL)
        for name in ("robots_0", "robots_1"):
            assert procs[name].wait(timeout=30) == 0, name
            assert "world silent for 3.0 s; exiting" in (tmp_path / f"{name}.log").read_text()
    finally:
        stop(list(procs.values()))


def test_launcher_names_the_dead_world_and_fails(tmp_path, ros_domain_id):
    launcher = subprocess.Popen(
        [
            "swarm-launch",
            "--robots",
            "40",
            "--leaders",
            "3",
            "--max-time",
            "300",
            "--log-dir",
            str(tmp_path),
            "--domain-id",
            str(ros_domain_id),
            "--set",
            "silence_timeout=3.0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    try:
        wait_for_line(tmp_path / "world.log", "all robots hosted; running", 60)
        world = next(
            p
            for p in psutil.Process(launcher.pid).children()
            if p.cmdline()[1:2] and p.cmdline()[1].endswith("/world")
        )
        world.kill()
        out, err = launcher.communicate(timeout=60)
    finally:
        if launcher.poll() is None:
            launcher.kill()
    assert launcher.returncode == 1
    assert "world exited with code -9" in err


def batch(ids: list[int], leaders: int, speed: float) -> bytes:
    """A serialized CommandBatch for robots `ids` made for `leaders` leaders, all driving at
    `speed`."""
    command = np.tile([speed, 0.0], (len(ids), 1))
    return wire.commands_to_raw(0, np.array(ids), command, Broadcast.initial(len(ids), leaders))


def test_another_leader_count_is_dropped_with_a_warning_and_the_run_ends(
    tmp_path, ros_domain_id, rclpy_context
):
    """r1 runs with leaders 5 in a 3-leader world, and an intruder publishes commands made for
    4 leaders and commands of 1e6 m/s: no node crashes, each problem is logged naming the
    sender, r1's robots are lost and the run ends with a result."""
    procs, result = small_run(
        tmp_path,
        ros_env(ros_domain_id),
        "realtime",
        max_time=30.0,
        timeouts=(),
        robot_leaders=(3, 5),
        warmup_ticks=600,  # no disconnection before 10 s: r1 is lost first (robot_timeout 5 s)
    )
    node = rclpy.create_node("intruder", context=rclpy_context)
    try:
        publisher = node.create_publisher(CommandBatch, topics.COMMANDS, topics.STREAM)
        wait_for_line(tmp_path / "world.log", "all robots hosted; running", 60)
        deadline = time.monotonic() + 30
        while publisher.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.1)
        for _ in range(20):
            publisher.publish(batch([0, 1], leaders=4, speed=0.1))
            publisher.publish(batch([25], leaders=3, speed=1e6))
            time.sleep(0.05)
        assert procs["evaluator"].wait(timeout=120) == 0
        assert procs["robots_1"].wait(timeout=30) == 0, "r1 exits cleanly, it does not crash"
        assert procs["world"].wait(timeout=30) == 0
    finally:
        node.destroy_node()
        stop(list(procs.values()))
    world_log = (tmp_path / "world.log").read_text()
    r1_log = (tmp_path / "robots_1.log").read_text()
    assert (
        "malformed CommandBatch from robot process r0 (robots [0, 1]...) dropped: "
        "4 leaders, expected 3" in world_log
    )
    assert world_log.count("malformed CommandBatch from robot process r0") == 1, "throttled"
    assert world_log.count("robot 25: motion command above 1 m/s clamped") == 1
    assert (
        "malformed LocalViewBatch from /swarm/r1/views (published by /world) dropped: "
        "3 leaders, expected 5" in r1_log
    )
    assert "robot process r1 silent" in world_log
    assert json.loads(result.read_text())["robots"] == 40


class Flood:
    """A node publishing on r1's views topic at `rate` msg/s: copies of the world's newest view
    to r1 alternating with empty views, from a thread of its own."""

    def __init__(self, context, rate: float) -> None:
        self.node = rclpy.create_node("intruder", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        self.topic = topics.batch_views("r1")
        self.publisher = self.node.create_publisher(LocalViewBatch, self.topic, topics.STREAM)
        self.newest = LocalViewBatch()
        self.newest.heard.leaders = 3
        self.node.create_subscription(LocalViewBatch, self.topic, self.copy, topics.STREAM)
        self.rate, self.sent, self.seconds = rate, 0, 0.0
        self.running = threading.Event()
        self.thread = threading.Thread(target=self.flood, daemon=True)

    def copy(self, msg: LocalViewBatch) -> None:
        if len(msg.ids):
            self.newest = msg

    def flood(self) -> None:
        empty = LocalViewBatch()
        empty.heard.leaders = 3
        start = time.monotonic()
        while self.running.is_set():
            self.executor.spin_once(timeout_sec=0.0)
            self.publisher.publish(self.newest if self.sent % 2 else empty)
            self.sent += 1
            self.seconds = time.monotonic() - start
            time.sleep(max(0.0, self.sent / self.rate - self.seconds))

    def __enter__(self) -> Flood:
        self.running.set()
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.running.clear()
        self.thread.join(timeout=10)
        self.executor.shutdown()
        self.node.destroy_node()


def test_a_flooded_views_topic_costs_in_proportion(tmp_path, ros_domain_id, rclpy_context):
    """1,000 msg/s of replayed and empty views on r1's topic: the lockstep run loses no answer,
    ends as the headless engine does, and runs at more than 10 ticks/s (before the robots
    dropped copies unread, r1 fell behind, 740 answers were lost and then its robots)."""
    procs, result = small_run(tmp_path, ros_env(ros_domain_id), timeouts=())
    try:
        with Flood(rclpy_context, rate=1000.0) as flood:
            assert procs["evaluator"].wait(timeout=240) == 0
        assert procs["world"].wait(timeout=30) == 0
    finally:
        stop(list(procs.values()))
    scenario, params = load_trial(None, robots=40, leaders=3, max_time=60.0)
    reference = Trial(scenario, params).run()
    outcome = json.loads(result.read_text())
    world_log = (tmp_path / "world.log").read_text()
    r1_log = (tmp_path / "robots_1.log").read_text()
    resent = re.findall(r"views resent (\d+) times", world_log)
    rate, speed = flood.sent / flood.seconds, outcome["steps_per_s"]
    print(f"flood {rate:.0f} msg/s, {speed:.1f} ticks/s, views resent {resent} times")
    assert rate > 500
    assert ", 0 answers lost" in world_log
    assert outcome["steps"] == reference.steps
    assert outcome["steiner_length"] == pytest.approx(reference.steiner_length, abs=1e-9)
    assert speed > 10.0
    assert "stale LocalViewBatch from /swarm/r1/views (published by /intruder, /world)" in r1_log
    assert "malformed LocalViewBatch from /swarm/r1/views" in r1_log
    assert "no robots" in r1_log


def test_decoding_refuses_another_leader_count():
    """Every message that carries broadcasts, batch or per robot, names the mismatch."""
    own3, own5 = Broadcast.initial(1, 3), Broadcast.initial(1, 5)
    single = wire.robot_commands_to_raw(0, np.array([7]), np.zeros((1, 2)), own5)
    assert "values for 3 leaders" in wire.robot_commands_from_raw(single, 3)[3][0]
    with pytest.raises(wire.WireError, match="4 leaders, expected 3"):
        wire.commands_from_fields(wire.command_fields(batch([0], leaders=4, speed=0.0)), 3)
    trial, _, recorded = lossy_trial()
    trial.step()
    sensing, view, _ = recorded[-1]
    senders, heard_row, heard = distinct_heard(view)
    raw = wire.views_to_raw(sensing.ids, view, senders, heard_row, heard)
    with pytest.raises(wire.WireError, match="3 leaders, expected 5"):
        wire.views_from_raw(raw, lambda ids: Broadcast.initial(ids.size, 5))
    one = wire.robot_views_to_raw(sensing.ids[:1], select(view, np.array([0])))
    assert "heard.leaders: 3, expected 5" in wire.robot_views_from_raw(one, 5)[1][0]
    decoded, errors = wire.robot_views_from_raw(one, 3)
    assert errors == [""] and wire.robot_views_batch(decoded, own3).heard.leaders == 3


@pytest.mark.parametrize(
    "change, problem",
    [
        ({"x": [0.0]}, "x: 1 values, expected 3"),
        ({"ids": [0, 2, 2]}, "ids not ascending"),
        ({"ids": [0, 1, 9]}, "ids not ascending within 0..4"),
        ({"y": [0.0, float("nan"), 1.0]}, "non-finite positions"),
        ({"leader_ids": [3]}, "leader ids not among the live robots"),
    ],
)
def test_malformed_ground_truth_is_refused(change, problem):
    """The evaluator drops these (swarm_robot.drops) instead of crashing on them."""
    good = {"robots": 5, "ids": [0, 1, 2], "x": [0.0, 1.0, 2.0], "y": [0.0] * 3, "leader_ids": [0]}
    assert wire.truth_from_msg(GroundTruth(**good))[0].tolist() == [0, 1, 2]
    with pytest.raises(wire.WireError, match=problem):
        wire.truth_from_msg(GroundTruth(**{**good, **change}))


def test_noise_and_loss_keep_a_400_robot_swarm_working():
    scenario, params = load_trial(
        None,
        robots=400,
        leaders=5,
        max_time=600.0,
        bearing_noise=0.05,
        distance_noise=0.05,
        heading_noise=0.05,
        message_loss=0.1,
    )
    trial = Trial(scenario, params)
    for _ in range(400):
        sensing = trial.world.sense()
        assert np.isfinite(sensing.rel_pos).all()
        assert trial.step() is None
    view = trial.medium.views(trial.world.sense(), trial.broadcasts, trial.tick)
    assert np.isfinite(view.heard.density).all() and np.isfinite(view.own.leader_velocity).all()
    assert trial.broadcasts.leader_hops.max(initial=0) < 1000


def lossy_trial(**overrides):
    """A 100-robot trial (strategy all) with 30% message loss whose views are recorded, with
    the broadcast table each view was assembled from, as (sensing, view, table) per tick."""
    settings = {"robots": 100, "leaders": 3, "max_time": 60.0, "message_loss": 0.3}
    scenario, params = load_trial(None, **{**settings, **overrides})
    trial = Trial(scenario, params)
    recorded = []
    views = trial.medium.views

    def record(sensing, broadcasts, tick):
        view = views(sensing, broadcasts, tick)
        recorded.append((sensing, view, broadcasts.copy()))
        return view

    trial.medium.views = record
    return trial, params, recorded


def test_a_lost_message_leaves_the_broadcast_of_the_tick_last_heard():
    trial, _, recorded = lossy_trial()
    for _ in range(150):
        assert trial.step() is None
    stale = 0
    for tick, (sensing, view, _) in enumerate(recorded):
        assert np.array_equal(view.neighbour_id, sensing.ids[sensing.sender])
        for age in range(4):
            links = np.flatnonzero(sensing.age == age)
            table = recorded[tick - age][2]  # what the senders had said when last heard
            for f in fields(Broadcast):
                heard, said = getattr(view.heard, f.name), getattr(table, f.name)
                assert np.array_equal(heard[links], said[view.neighbour_id[links]]), f.name
            stale += links.size if age else 0
    assert stale > 1000 and recorded[-1][0].age.max() == 3


def test_lossy_runs_are_reproducible_and_loss_0_ignores_the_timeout():
    runs = []
    for overrides in ({}, {}, {"message_loss": 0.0}, {"message_loss": 0.0, "neighbour_timeout": 0}):
        trial, _, _ = lossy_trial(**overrides)
        for _ in range(200):
            trial.step()
        runs.append((trial.world.positions.copy(), trial.broadcasts.copy()))
    for (pos_a, said_a), (pos_b, said_b) in (runs[:2], runs[2:]):
        assert np.array_equal(pos_a, pos_b)
        for f in fields(Broadcast):
            assert np.array_equal(getattr(said_a, f.name), getattr(said_b, f.name)), f.name
    assert not np.array_equal(runs[0][0], runs[2][0])


def test_a_lossy_view_on_the_wire_decides_as_headless():
    trial, params, recorded = lossy_trial()
    for _ in range(150):
        trial.step()
    sensing, view, _ = recorded[-1]
    assert sensing.age.any()
    senders, heard_row, heard = distinct_heard(view)
    raw = wire.views_to_raw(sensing.ids, view, senders, heard_row, heard)
    ids, received = wire.views_from_raw(raw, lambda _: view.own)
    whole, sent = controller.step(view, params), controller.step(received, params)
    assert np.array_equal(ids, sensing.ids) and np.array_equal(whole.command, sent.command)
    for f in fields(Broadcast):
        assert np.array_equal(getattr(whole.broadcast, f.name), getattr(sent.broadcast, f.name))


def test_bad_commands_are_clamped_and_logged_once_per_robot(caplog):
    scenario, params = load_trial(None, robots=30, leaders=2, warmup_ticks=0)
    trial = Trial(scenario, params)
    commands = np.zeros((30, 2))
    commands[3] = np.nan
    commands[4] = [np.inf, 0.0]
    commands[5] = [50.0, 0.0]
    with caplog.at_level("WARNING"):
        for _ in range(5):
            trial.world.sense()
            trial.world.step(commands)
    assert np.isfinite(trial.world.positions).all()
    assert np.linalg.norm(trial.world.velocities, axis=1).max() <= 1.05 * scenario.max_speed
    warned = [r.getMessage() for r in caplog.records]
    assert sum("robot 3:" in m for m in warned) == 1 and sum("robot 4:" in m for m in warned) == 1
    assert warned.count("robot 5: motion command above 1 m/s clamped") == 1
    assert len(warned) == 3, "only the bad commands are logged"


@pytest.mark.parametrize(
    "config, needle",
    [
        ("strategy: fast\n", "strategy"),
        ("radio_range: -1.2\n", "radio_range"),
        ("robots: 3\nleaders: 5\n", "leaders"),
        ("failure_rate: 1.5\n", "failure_rate"),
        ("colour: blue\n", "colour"),
        ("controller:\n  weight_tension: fast\n", "controller"),
        ("controller:\n  colour: 1.0\n", "colour"),
        ("robots: [unclosed\n", "not valid YAML"),
    ],
)
def test_bad_configuration_exits_2_naming_the_key(tmp_path, config, needle):
    path = tmp_path / "trial.yaml"
    path.write_text(config)
    done = subprocess.run(
        [sys.executable, "-m", "swarm_eval.experiments.sim", "--config", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert done.returncode == 2, done.stderr
    assert needle in done.stderr


def interrupted_kernel() -> None:
    """What a compiled kernel raises when Ctrl-C lands in the Python it calls back into."""
    try:
        raise KeyboardInterrupt
    except KeyboardInterrupt as interrupt:
        raise SystemError("CPUDispatcher returned a result with an exception set") from interrupt


@pytest.mark.parametrize("interrupted", [True, False])
def test_ctrl_c_inside_a_kernel_ends_a_node_quietly_and_other_errors_still_show(
    ros_domain_id, interrupted
):
    rclpy.init(domain_id=ros_domain_id)
    node = Node("interrupted_kernel")

    def body() -> None:
        with spinning(node):
            if interrupted:
                interrupted_kernel()
            raise SystemError("a real error")

    if interrupted:
        body()
    else:
        with pytest.raises(SystemError, match="a real error"):
            body()
    assert not rclpy.ok()


def test_ctrl_c_inside_a_kernel_stops_swarm_sim_with_130(monkeypatch, capsys):
    def run(self, on_tick=None):  # noqa: ANN001, ANN202, ARG001 (Trial.run's signature)
        interrupted_kernel()

    monkeypatch.setattr(Trial, "run", run)
    assert sim.main(["--robots", "10", "--leaders", "2"]) == 130
    assert "interrupted in trial 1 of 1" in capsys.readouterr().err
