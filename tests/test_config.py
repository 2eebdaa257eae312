"""One configuration path: the schemas, the YAML reader, and every entry point refusing bad
input with exit code 2 and one line naming the key (real commands in subprocesses, and a real
world node whose parameters are set over its parameter services)."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import time
from dataclasses import fields

import pytest
from processes import ros_env, stop, wait_for_line

from swarm_eval.config import apply_changes, load_trial, output_dir, output_file
from swarm_robot.params import SCHEMA as CONTROLLER_SCHEMA
from swarm_robot.params import ControllerParams
from swarm_robot.schema import ConfigError, load_yaml_text
from swarm_world.scenario import LIMITS, MAX_ROBOTS, Scenario

pytestmark = pytest.mark.timeout(120)


def run(argv: list[str], env: dict | None = None, **kw) -> subprocess.CompletedProcess:
    return subprocess.run(
        argv, capture_output=True, text=True, timeout=90, stdin=subprocess.DEVNULL, env=env, **kw
    )


def assert_refused(done: subprocess.CompletedProcess, needle: str) -> None:
    """Exit code 2 and exactly one line on stderr, naming `needle`, no traceback."""
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2, done.stderr
    assert len(lines) == 1 and needle in lines[0], done.stderr


# --- schemas and the YAML reader -------------------------------------------------------------


def test_yaml_reads_exponent_floats_and_keeps_yaml_1_1_words_strings():
    assert load_yaml_text("{a: 5e-3, b: 1E+2, c: on, d: yes, e: 0x10}", "x") == {
        "a": 0.005,
        "b": 100.0,
        "c": "on",
        "d": "yes",
        "e": 16,
    }
    assert math.isnan(load_yaml_text(".nan", "x"))


def test_every_controller_field_is_a_key_with_a_finite_default_check():
    """Schema from the dataclass fields: a new ControllerParams field is a key at once."""
    assert list(CONTROLLER_SCHEMA.keys) == [f.name for f in fields(ControllerParams)]
    for key in CONTROLLER_SCHEMA.keys.values():
        if key.kind is float:
            with pytest.raises(ConfigError, match=key.name):
                ControllerParams().replace(**{key.name: math.inf})


def test_every_scenario_key_is_described():
    assert set(LIMITS) == {f.name for f in fields(Scenario)}
    assert all(limit.doc for limit in LIMITS.values())


@pytest.mark.parametrize(
    "text, needle",
    [
        ("controller: {weight_flocking: .nan}\n", "controller.weight_flocking: nan"),
        ("controller: {weight_tension: .inf}\n", "controller.weight_tension: inf"),
        ("controller: {radio_range: 2.0}\n", "controller.radio_range: set it at the top level"),
        (f"seed: {2**70}\n", "seed"),
        (f"robots: {MAX_ROBOTS + 1}\n", "robots"),
        ("- 1\n", "--config: "),
    ],
)
def test_bad_trial_files_name_the_key(tmp_path, text, needle):
    path = tmp_path / "trial.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as error:
        load_trial(path)
    assert str(error.value).startswith(needle.split(":")[0]) and needle in str(error.value)


def test_trial_file_with_exponent_floats(tmp_path):
    path = tmp_path / "trial.yaml"
    path.write_text("failure_rate: 5e-3\nbearing_noise: 5e-2\ncontroller:\n  weight_help: 3e-1\n")
    scenario, params = load_trial(path)
    assert (scenario.failure_rate, scenario.bearing_noise, params.weight_help) == (0.005, 0.05, 0.3)


def test_apply_changes_routes_keys_to_scenario_or_controller():
    scenario, controller = apply_changes(
        Scenario(), {"weight_help": 0.5}, {"robots": 50, "radio_range": 1.5, "weight_leader": 2}
    )
    assert (scenario.robots, scenario.radio_range) == (50, 1.5)
    assert controller == {"weight_help": 0.5, "weight_leader": 2.0}
    assert isinstance(controller["weight_leader"], float)
    with pytest.raises(ConfigError, match="colour: unknown key"):
        apply_changes(Scenario(), {}, {"colour": 1})
    with pytest.raises(ConfigError, match="weight_leader"):
        apply_changes(Scenario(), {}, {"weight_leader": math.nan})


def test_output_paths(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("")
    assert output_file("--out", tmp_path / "new" / "r.csv") == tmp_path / "new" / "r.csv"
    with pytest.raises(ConfigError, match="is a directory"):
        output_file("--out", tmp_path)
    with pytest.raises(ConfigError, match="which is a file"):
        output_file("--out", a_file / "r.csv")
    with pytest.raises(ConfigError, match="is a file"):
        output_dir("--log-dir", a_file)


# --- the commands ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--trials", "0"], "--trials"),
        (["--trials", "-3"], "--trials"),
        (["--robots", "100000"], "robots"),
        (["--seed", str(2**70)], "seed"),
        (["--robots", "many"], "--robots"),
        (["--config", "/nonexistent.yaml"], "--config"),
        (["--config", "/tmp"], "--config"),
    ],
)
def test_swarm_sim_refuses(args, needle):
    assert_refused(run(["swarm-sim", *args]), needle)


def test_swarm_sim_refuses_files(tmp_path):
    latin = tmp_path / "latin1.yaml"
    latin.write_bytes("strategy: \xe9\n".encode("latin-1"))
    assert_refused(run(["swarm-sim", "--config", str(latin)]), "UTF-8")
    nan = tmp_path / "nan.yaml"
    nan.write_text("controller: {weight_flocking: .nan}\n")
    assert_refused(run(["swarm-sim", "--config", str(nan)]), "controller.weight_flocking")


def test_swarm_sim_takes_exponent_floats(tmp_path):
    path = tmp_path / "trial.yaml"
    path.write_text("robots: 10\nleaders: 2\nmax_time: 2.0\nfailure_rate: 5e-3\n")
    done = run(["swarm-sim", "--config", str(path), "--trials", "2"])
    assert done.returncode == 0, done.stderr
    results = [json.loads(line) for line in done.stdout.splitlines()]
    assert [(r["failure_rate"], r["seed"]) for r in results] == [(0.005, 0), (0.005, 1)]


def test_swarm_sim_shows_progress_and_stops_cleanly_on_ctrl_c():
    proc = subprocess.Popen(
        ["swarm-sim", "--robots", "3000", "--max-time", "600"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        stdin=subprocess.DEVNULL,
    )
    try:
        line = proc.stderr.readline()  # the first progress line, after 10 s
        assert line.startswith("swarm-sim: trial 1/1, t = "), line
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=30)
    finally:
        stop([proc])
    assert proc.returncode == 130
    assert "Traceback" not in rest and "interrupted in trial 1 of 1" in rest


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--set", "step_timeout=-5"], "step_timeout"),
        (["--set", "weight_tension=.nan"], "weight_tension"),
        (["--set", "x=[1,"], "x: unknown"),
        (["--set", "topics=[1,"], "topics: not valid YAML"),
        (["--set", "result_path=5"], "result_path: set by swarm-launch; use --result"),
        (["--set", "novalue"], "--set"),
        (["--seed", str(2**70)], "seed"),
        (["--robots", "100000"], "robots"),
        (["--processes", "0"], "--processes"),
        (
            ["--set", "leader_trajectory=fixed_directions", "--set", "leader_params={angles: [0]}"],
            "leader_params",
        ),
    ],
)
def test_swarm_launch_refuses(args, needle):
    assert_refused(run(["swarm-launch", *args]), needle)


def test_swarm_launch_refuses_params_files_and_paths(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("")
    trial = tmp_path / "trial.yaml"
    trial.write_text("robots: 50\n")
    listed = tmp_path / "list.yaml"
    listed.write_text("- 1\n")
    latin = tmp_path / "latin1.yaml"
    latin.write_bytes("/**: {ros__parameters: {strategy: \xe9}}\n".encode("latin-1"))
    for args, needle in [
        (["--params-file", str(trial)], "a trial YAML goes to swarm-sim"),
        (["--params-file", str(listed)], "not a list"),
        (["--params-file", str(latin)], "not UTF-8"),
        (["--log-dir", str(a_file)], "--log-dir"),
        (["--result", str(tmp_path)], "--result"),
        (["--result", str(a_file / "r.json")], "--result"),
    ]:
        assert_refused(run(["swarm-launch", *args]), needle)


def test_swarm_sweep_refuses_output_paths(tmp_path):
    a_file = tmp_path / "file"
    a_file.write_text("")
    small = ["--robots", "10", "--leaders", "2", "--max-time", "1", "--trials", "1"]
    for out, needle in [(tmp_path, "is a directory"), (a_file / "r.csv", "which is a file")]:
        assert_refused(run(["swarm-sweep", *small, "--out", str(out)]), needle)
    # A read-only directory; root runs the command without its override of file permissions.
    read_only = tmp_path / "read_only"
    read_only.mkdir(mode=0o555)
    read_only.chmod(0o555)
    unprivileged = ["setpriv", "--bounding-set=-dac_override,-dac_read_search", "--"]
    prefix = unprivileged if os.geteuid() == 0 else []
    done = run([*prefix, "swarm-sweep", *small, "--out", str(read_only / "r.csv")])
    assert_refused(done, "is not writable")


# --- the nodes ---------------------------------------------------------------------------------


def test_nodes_refuse_bad_parameters(tmp_path, ros_domain_id):
    env = ros_env(ros_domain_id)
    trial = tmp_path / "trial.yaml"
    trial.write_text("robots: 50\n")
    for argv, needle in [
        (["world", "--ros-args", "-p", "robots:=[1,"], "bad ROS arguments"),
        (["world", "--ros-args", "--params-file", str(trial)], "ros__parameters"),
        (["world", "--ros-args", "-p", "robots:=100000"], "robots"),
        (["world", "--ros-args", "-p", "mode:=bogus"], "mode"),
        (["world", "--ros-args", "-p", 'robots:="many"'], "robots"),
        (["robots", "--ros-args", "-p", "weight_tension:=.nan"], "weight_tension"),
        (["evaluator", "--ros-args", "-p", f"result_path:={tmp_path}"], "result_path"),
        (["recorder", "--ros-args", "-p", f"bag:={trial}"], "bag"),
    ]:
        assert_refused(run(argv, env=env), needle)


def test_runtime_parameters_over_the_parameter_services(tmp_path, ros_domain_id, rclpy_context):
    """`ros2 param set` semantics through the real SetParameters/DescribeParameters services
    of a running world: fixed keys are read-only, runtime keys are checked by the schema."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    log = tmp_path / "world.log"
    world = subprocess.Popen(
        ["world", "--ros-args", "-p", "robots:=4", "-p", "leaders:=2", "-p", "step_timeout:=5"],
        stdout=log.open("w"),
        stderr=subprocess.STDOUT,
        env=ros_env(ros_domain_id),
        stdin=subprocess.DEVNULL,
    )
    node = Node("param_test", context=rclpy_context)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    client = AsyncParameterClient(node, "world")

    def call(future):
        executor.spin_until_future_complete(future, timeout_sec=10)
        assert future.done()
        return future.result()

    def set_one(name, value):
        return call(client.set_parameters([Parameter(name, value=value)])).results[0]

    try:
        wait_for_line(log, "waiting for robot processes", 30)
        assert client.wait_for_services(timeout_sec=10)
        for name, value in [("max_time", 5.0), ("robots", 1000), ("mode", "bogus")]:
            result = set_one(name, value)
            assert not result.successful and "read-only" in result.reason, (name, result)
        result = set_one("robots", "many")
        assert not result.successful
        result = set_one("step_timeout", -1.0)  # outside the descriptor's range
        assert not result.successful and "step_timeout out of range" in result.reason
        result = set_one("step_timeout", 0.0)  # on its open edge: the schema's on-set check
        assert not result.successful and "step_timeout: 0.0 not allowed; must be" in result.reason
        result = set_one("truth_every", "often")
        assert not result.successful
        values = call(client.get_parameters(["step_timeout", "robots"])).values
        assert (values[0].double_value, values[1].integer_value) == (5.0, 4)
        assert set_one("step_timeout", 0.5).successful
        wait_for_line(log, "step_timeout=0.5", 10)
        robots, step = call(client.describe_parameters(["robots", "step_timeout"])).descriptors
        assert robots.read_only and robots.type == ParameterType.PARAMETER_INTEGER
        assert "number of robots" in robots.description
        assert robots.integer_range[0].from_value == 1
        assert robots.integer_range[0].to_value == MAX_ROBOTS
        assert not step.read_only and "[s]" in step.description
        assert step.type == ParameterType.PARAMETER_DOUBLE
    finally:
        executor.shutdown()
        node.destroy_node()
        stop([world])


def test_int_for_float_and_leader_params_reach_the_world(tmp_path, ros_domain_id):
    """The world takes an integer for a float key and leader_params as YAML text."""
    log = tmp_path / "world.log"
    argv = ["world", "--ros-args", "-p", "robots:=4", "-p", "leaders:=2", "-p", "max_time:=5"]
    argv += ["-p", "leader_trajectory:=fixed_directions"]
    argv += ["-p", 'leader_params:="{angles: [0, 3.14]}"']
    world = subprocess.Popen(
        argv, stdout=log.open("w"), stderr=subprocess.STDOUT, env=ros_env(ros_domain_id)
    )
    try:
        wait_for_line(log, "waiting for robot processes", 30)
        time.sleep(0.2)
        assert world.poll() is None
    finally:
        stop([world])
    assert "Traceback" not in log.read_text()


def test_launch_types_params_file_and_set_values(tmp_path):
    """A params file's 5e-3 and --set step_timeout=5 reach every node as floats."""
    from swarm_eval.ros import launch

    params = tmp_path / "params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    failure_rate: 5e-3\n    max_time: 30\n")
    argv = ["--params-file", str(params), "--set", "step_timeout=5", "--set", "bearing_noise=5e-2"]
    argv += ["--set", "leader_trajectory=fixed_directions"]
    argv += ["--set", "leader_params={angles: [0, 1, 2, 3, 4]}"]
    shared = launch.shared_parameters(launch.parser().parse_args(argv))
    assert shared["step_timeout"] == 5.0 and isinstance(shared["step_timeout"], float)
    assert (shared["failure_rate"], shared["max_time"], shared["bearing_noise"]) == (
        0.005,
        30.0,
        0.05,
    )
    assert shared["leader_params"] == {"angles": [0, 1, 2, 3, 4]}


def test_readme_trial_yaml_is_a_valid_trial(repo_root, tmp_path):
    """The README's configuration example, exponent floats and all, reads as documented."""
    text = (repo_root / "README.md").read_text()
    block = text.split("## Configuration", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    path = tmp_path / "trial.yaml"
    path.write_text(block)
    scenario, params = load_trial(path)
    assert (scenario.failure_rate, scenario.bearing_noise, scenario.message_loss) == (
        0.005,
        0.05,
        0.1,
    )
    assert scenario.leader_trajectory == "fixed_directions" and params.weight_help == 0.3
