"""The distributed system: real world, robot and evaluator processes over real DDS.

Each run is small (a few dozen robots) and must reproduce the headless engine exactly.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from processes import ros_env, start, stop

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_world.ideal import KinematicDiscs
from swarm_world.motion.physics import DiscPhysics

pytestmark = pytest.mark.timeout(300)


def launch(tmp_path: Path, domain: int, *args: str, timeout: float = 240) -> dict:
    """Run swarm-launch to its end; the result JSON it wrote (with final positions)."""
    log_dir = tmp_path / "logs"
    done = subprocess.run(
        ["swarm-launch", "--log-dir", str(log_dir), "--domain-id", str(domain), *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        stdin=subprocess.DEVNULL,
    )
    assert done.returncode == 0, done.stderr + "".join(
        f"\n--- {log.name}\n{log.read_text()[-3000:]}" for log in log_dir.glob("*.log")
    )
    printed = json.loads(done.stdout.strip().splitlines()[-1])
    full = json.loads((log_dir / "result.json").read_text())
    assert printed == {k: v for k, v in full.items() if k not in ("ids", "x", "y")}
    return full


def headless(physics: type = DiscPhysics, **scenario: object) -> tuple[dict, np.ndarray]:
    """The same trial in the headless engine: its result and the final live positions."""
    s, params = load_trial(None, **scenario)
    trial = Trial(s, params, physics)
    result = trial.run()
    truth = trial.world.ground_truth()
    return vars(result), truth.positions


def assert_same_run(distributed: dict, reference: dict, positions: np.ndarray) -> None:
    for key in ("disconnected", "steps", "alive", "t_disconnect"):
        assert distributed[key] == reference[key], key
    assert distributed["steiner_length"] == pytest.approx(reference["steiner_length"], abs=1e-9)
    final = np.column_stack((distributed["x"], distributed["y"]))
    np.testing.assert_allclose(final, positions, atol=1e-9)


LAUNCH_OPTIONS = ("strategy", "robots", "leaders", "max_time", "seed", "failure_rate")
"""Scenario keys that swarm-launch takes as options; it takes the others with --set."""
PATIENT = ("--set", "step_timeout=10.0", "--set", "robot_timeout=20.0")
"""Lockstep timeouts no loaded 2-core machine reaches, so that no answer is lost and the run
is the headless one (with the default 2 s, a process starved for CPU loses answers)."""


def launch_trial(tmp_path: Path, domain: int, trial: dict, *extra: str) -> dict:
    """`launch` of the scenario `trial` (the keyword arguments of `headless`)."""
    args = []
    for key, value in trial.items():
        if key in LAUNCH_OPTIONS:
            args += [f"--{key.replace('_', '-')}", str(value)]
        else:
            args += ["--set", f"{key}={value}"]
    return launch(tmp_path, domain, *PATIENT, *args, *extra)


def test_batch_mode_reproduces_the_headless_run(tmp_path, ros_domain_id):
    trial = dict(strategy="all", robots=60, leaders=3, max_time=60.0, seed=0)
    distributed = launch_trial(tmp_path, ros_domain_id, trial, "--processes", "2")
    reference, positions = headless(**trial)
    assert distributed["disconnected"]
    assert_same_run(distributed, reference, positions)
    assert list(distributed) == [*reference, "ids", "x", "y"], "one TrialResult for both"


def test_strategy_stretch_over_ros_reproduces_the_headless_run(tmp_path, ros_domain_id):
    """Our strategy runs like the paper's: the demand it broadcasts crosses the batch messages,
    and the evaluator node says where the swarm broke exactly as swarm-sim does."""
    trial = dict(strategy="stretch", robots=40, leaders=3, max_time=90.0, seed=1)
    distributed = launch_trial(tmp_path, ros_domain_id, trial, "--processes", "2")
    reference, positions = headless(**trial)
    assert distributed["disconnected"]
    assert_same_run(distributed, reference, positions)
    for key in ("detached_robots", "detached_leaders", "gap_robots"):
        assert distributed[key] == reference[key], key
    for key in ("gap_m", "gap_leader_m", "thin_share", "tree_length"):
        assert distributed[key] == pytest.approx(reference[key], abs=1e-9), key


def test_noisy_lossy_run_reproduces_the_headless_run(tmp_path, ros_domain_id):
    """5% noise and 10% loss: stale neighbours (the medium's older broadcast tables) cross the
    batch messages and the run is still the headless one, to the bit."""
    faults = dict(message_loss=0.1, bearing_noise=0.05, distance_noise=0.05, heading_noise=0.05)
    trial = dict(strategy="all", robots=30, leaders=2, max_time=40.0, seed=2, **faults)
    distributed = launch_trial(tmp_path, ros_domain_id, trial)
    reference, positions = headless(**trial)
    assert distributed["disconnected"]
    assert_same_run(distributed, reference, positions)


def test_leader_params_and_typed_sets_reach_the_nodes(tmp_path, ros_domain_id):
    """leader_params (YAML text on the ROS side), an integer for a float key and exponent
    floats go through swarm-launch --set to the nodes and give the headless run."""
    trial = dict(
        strategy="leader",
        robots=12,
        leaders=2,
        max_time=20.0,
        seed=1,
        leader_trajectory="fixed_directions",
        leader_params={"angles": [0, 3.14]},
        bearing_noise=5e-2,
    )
    distributed = launch_trial(tmp_path, ros_domain_id, trial, "--set", "step_timeout=5")
    reference, positions = headless(**trial)
    assert_same_run(distributed, reference, positions)
    reference_radial, _ = headless(**{**trial, "leader_trajectory": "radial", "leader_params": {}})
    assert reference_radial["steiner_length"] != pytest.approx(reference["steiner_length"])


def test_per_robot_mode_reproduces_the_headless_run(tmp_path, ros_domain_id):
    trial = dict(strategy="all", robots=8, leaders=2, max_time=20.0, seed=0, failure_rate=0.05)
    distributed = launch_trial(
        tmp_path, ros_domain_id, trial, "--mode", "per_robot", "--processes", "2"
    )
    reference, positions = headless(**trial)
    assert distributed["disconnected"]
    assert distributed["alive"] < 8
    assert_same_run(distributed, reference, positions)


def test_swapped_ideal_world_runs_the_same_robots(tmp_path, ros_domain_id):
    trial = dict(strategy="leader", robots=30, leaders=2, max_time=40.0, seed=2)
    distributed = launch_trial(tmp_path, ros_domain_id, trial, "--world", "ideal_world")
    reference, positions = headless(KinematicDiscs, **trial)
    pymunk_reference, _ = headless(**trial)
    assert distributed["disconnected"]
    assert_same_run(distributed, reference, positions)
    assert distributed["steps"] != pymunk_reference["steps"]


def test_robot_process_started_after_the_world_joins(tmp_path, ros_domain_id):
    env = ros_env(ros_domain_id)
    common = ["-p", "robots:=20", "-p", "leaders:=2", "-p", "max_time:=30.0"]
    result = tmp_path / "result.json"
    procs = [
        start("world", ["world", "--ros-args", *common, "-p", "step_timeout:=10.0"], tmp_path, env),
        start(
            "evaluator",
            ["evaluator", "--ros-args", *common, "-p", f"result_path:={result}"],
            tmp_path,
            env,
        ),
        start(
            "robots_a",
            [
                "robots",
                "--ros-args",
                "-p",
                "first_id:=0",
                "-p",
                "count:=10",
                "-p",
                "leaders:=2",
                "-p",
                "process_name:=a",
            ],
            tmp_path,
            env,
        ),
    ]
    try:
        time.sleep(4.0)
        assert procs[0].poll() is None, "the world must wait for the missing robots"
        procs.append(
            start(
                "robots_b",
                [
                    "robots",
                    "--ros-args",
                    "-p",
                    "first_id:=10",
                    "-p",
                    "count:=10",
                    "-p",
                    "leaders:=2",
                    "-p",
                    "process_name:=b",
                ],
                tmp_path,
                env,
            )
        )
        assert procs[1].wait(timeout=180) == 0
        assert procs[0].wait(timeout=30) == 0
    finally:
        stop(procs)
    reference, positions = headless(strategy="all", robots=20, leaders=2, max_time=30.0)
    distributed = json.loads(result.read_text())
    assert_same_run(distributed, reference, positions)
    world_log = (tmp_path / "world.log").read_text()
    assert "joined: a with 10 robots" in world_log and "joined: b with 10 robots" in world_log


def test_bad_parameters_exit_2(tmp_path, ros_domain_id):
    env = ros_env(ros_domain_id)
    for argv, needle in [
        (["world", "--ros-args", "-p", "radio_range:=-1.0"], "radio_range"),
        (["world", "--ros-args", "-p", "leaders:=9", "-p", "robots:=5"], "leaders"),
        (["robots", "--ros-args", "-p", "strategy:=fast"], "strategy"),
        (["evaluator", "--ros-args", "-p", "failure_rate:=2.0"], "failure_rate"),
        ([sys.executable, "-m", "swarm_eval.ros.launch", "--set", "colour=blue"], "colour"),
    ]:
        done = subprocess.run(
            argv, capture_output=True, text=True, env=env, timeout=60, stdin=subprocess.DEVNULL
        )
        assert done.returncode == 2, (argv, done.stderr)
        assert needle in done.stderr, (argv, done.stderr)
