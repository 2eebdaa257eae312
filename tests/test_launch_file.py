"""`ros2 launch swarm_eval swarm.launch.py` starts what swarm-launch starts.

launch and launch_ros are not on PyPI, so here and in CI the launch file is checked
statically: it compiles, imports nothing but launch, launch_ros, swarm_eval.ros.launch_plan and
the standard library, builds its arguments and nodes from launch_plan, and is installed to
share/swarm_eval/launch; launch_plan itself runs here and gives swarm-launch's process plan,
naming only executables that the packages install. On a full ROS 2 install, where launch and
launch_ros import, test_launch_file_runs also runs the launch file through a LaunchService (a
short real run, compared with swarm-launch's); without them it is skipped and says so.
"""

from __future__ import annotations

import ast
import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from test_bag import module_domain
from test_packaging import declared_console_scripts

from swarm_eval.ros import launch, launch_plan
from swarm_eval.ros.launch_plan import RECORDER_READY, launch_arguments, run_plan, swarm_launch_argv
from swarm_world.scenario import ConfigError

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = ROOT / "swarm_eval" / "launch" / "swarm.launch.py"
INSTALLED = ROOT / "install" / "swarm_eval" / "share" / "swarm_eval" / "launch" / "swarm.launch.py"
LAUNCH_IMPORTABLE = all(importlib.util.find_spec(m) for m in ("launch_ros", "launch.actions"))
DOMAIN_OFFSET = 71
OPTIONS = {
    "params_file", "strategy", "robots", "leaders", "failure_rate", "seed", "max_time",
    "processes", "mode", "realtime", "world", "domain_id", "result", "bag", "log_dir", "set",
}  # fmt: skip


def plan_of(tmp_path: Path, **values: str):
    return run_plan({"log_dir": str(tmp_path), **values})


def test_launch_file_is_installed():
    assert INSTALLED.resolve() == LAUNCH_FILE.resolve(), "run make setup"


def test_launch_file_compiles_and_uses_launch_plan():
    """Static check (runs everywhere): a valid Python launch file built on launch_plan."""
    source = LAUNCH_FILE.read_text()
    compile(source, str(LAUNCH_FILE), "exec")
    tree = ast.parse(source)
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    packages = {m.split(".")[0] for m in imported} - set(sys.stdlib_module_names)
    assert packages == {"launch", "launch_ros", "swarm_eval"}
    assert "swarm_eval.ros.launch_plan" in imported
    from_plan = [
        alias.name
        for n in ast.walk(tree)
        if isinstance(n, ast.ImportFrom) and n.module == "swarm_eval.ros.launch_plan"
        for alias in n.names
    ]
    assert all(hasattr(launch_plan, name) for name in from_plan), from_plan
    functions = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert "generate_launch_description" in functions
    called = {
        n.func.id if isinstance(n.func, ast.Name) else n.func.attr
        for n in ast.walk(tree)
        if isinstance(n, ast.Call)
    }
    assert {"DeclareLaunchArgument", "launch_arguments", "run_plan", "Node"} <= called


def test_arguments_are_swarm_launchs_options():
    arguments = {a.name: a.description for a in launch_arguments()}
    assert set(arguments) == OPTIONS
    assert "base, leader, all" in arguments["strategy"]
    assert "default 2" in arguments["processes"]


def test_the_documented_command_plans_swarm_launchs_processes(tmp_path):
    bag = str(tmp_path / "bag")
    plan = plan_of(tmp_path, strategy="all", robots="400", processes="2", bag=bag)
    names = [n.name for n in plan.nodes]
    assert names == ["world", "recorder", "robots_0", "robots_1", "evaluator"]
    assert [(n.package, n.executable) for n in plan.nodes] == [
        ("swarm_world", "world"),
        ("swarm_eval", "recorder"),
        ("swarm_robot", "robots"),
        ("swarm_robot", "robots"),
        ("swarm_eval", "evaluator"),
    ]
    by_name = {n.name: n.arguments for n in plan.nodes}
    assert f"bag:={bag}" in by_name["recorder"]
    assert "first_id:=200" in by_name["robots_1"] and "count:=200" in by_name["robots_1"]
    assert "__node:=robots_1" in by_name["robots_1"], "each robots process its own node name"
    assert f"result_path:={tmp_path / 'result.json'}" in by_name["evaluator"]
    sim_time = [name for name, argv in by_name.items() if "use_sim_time:=true" in argv]
    assert sim_time == ["recorder"], "robots and evaluator take their time from the messages"
    assert all(
        n.arguments[:3] == ["--ros-args", "--params-file", str(plan.params)] for n in plan.nodes
    )
    shared = yaml.safe_load(plan.params.read_text())["/**"]["ros__parameters"]
    assert (shared["strategy"], shared["robots"], shared["leaders"]) == ("all", 400, 5)
    assert plan.domain_id is None, "the shell's domain, for RViz2 and Foxglove"
    argv = ["--strategy", "all", "--robots", "400", "--processes", "2", "--bag", bag]
    args = launch.parser().parse_args([*argv, "--log-dir", str(tmp_path)])
    expected = launch.plan(args, launch.shared_parameters(args), plan.params, tmp_path, plan.result)
    assert [[n.executable, *n.arguments] for n in plan.nodes] == [p.argv for p in expected]


def test_switches_repeated_values_and_domain(tmp_path):
    plan = plan_of(
        tmp_path, realtime="true", world="ideal_world", domain_id="42",
        set="weight_tension=4.0 weight_help=1", processes="3", robots="30",
    )  # fmt: skip
    world = plan.nodes[0]
    assert (world.package, world.executable) == ("swarm_world", "ideal_world")
    assert "mode:=realtime" in world.arguments
    shared = yaml.safe_load(plan.params.read_text())["/**"]["ros__parameters"]
    assert (shared["weight_tension"], shared["weight_help"]) == (4.0, 1)
    assert plan.domain_id == 42
    assert [n.name for n in plan.nodes].count("evaluator") == 1
    assert swarm_launch_argv({"realtime": "false", "bag": ""}) == []


@pytest.mark.parametrize(
    "values",
    [{"strategy": "best"}, {"set": "no_such_key=1"}, {"robots": "many"}, {"domain_id": "300"}],
)
def test_bad_arguments_are_refused_before_anything_starts(tmp_path, values):
    with pytest.raises(ConfigError):
        plan_of(tmp_path, **values)


@pytest.mark.parametrize("world", ["world", "ideal_world"])
def test_every_executable_is_installed_by_its_package(tmp_path, world):
    plan = plan_of(tmp_path, world=world, bag=str(tmp_path / "bag"))
    for node in plan.nodes:
        scripts = declared_console_scripts(ROOT / node.package / "setup.py")
        assert any(s.startswith(f"{node.executable} = ") for s in scripts), node
        exe = ROOT / "install" / node.package / "lib" / node.package / node.executable
        assert exe.is_file() and os.access(exe, os.X_OK), f"{exe}: ros2 run would not find it"


def test_robots_wait_for_the_recorders_log_line():
    recorder = (ROOT / "swarm_eval" / "swarm_eval" / "bags" / "recorder_node.py").read_text()
    assert 'f"recording {' in recorder and RECORDER_READY == "recording /swarm/ground_truth"


RUN_LAUNCH = """
import sys
from launch import LaunchDescription, LaunchService
from launch.actions import IncludeLaunchDescription
from launch.launch_description_sources import PythonLaunchDescriptionSource
path, *pairs = sys.argv[1:]
include = IncludeLaunchDescription(
    PythonLaunchDescriptionSource(path), launch_arguments=[p.split(":=", 1) for p in pairs]
)
service = LaunchService()
service.include_launch_description(LaunchDescription([include]))
sys.exit(service.run())
"""


@pytest.mark.skipif(
    not LAUNCH_IMPORTABLE,
    reason="launch/launch_ros not importable (not on PyPI): the launch file is checked statically",
)
def test_launch_file_runs(tmp_path, ros_domain_id):
    """Dynamic check (where launch imports): a short run through the launch file records its
    bag from tick 0 and gives swarm-launch's result for the same arguments."""
    domain = module_domain(ros_domain_id, DOMAIN_OFFSET)
    trial = {"robots": "24", "leaders": "3", "max_time": "4"}
    pairs = [f"{k}:={v}" for k, v in trial.items()]
    pairs += [f"bag:={tmp_path / 'bag'}", f"log_dir:={tmp_path}", f"domain_id:={domain}"]
    done = subprocess.run(
        [sys.executable, "-c", RUN_LAUNCH, str(INSTALLED), *pairs],
        capture_output=True,
        text=True,
        timeout=100,
    )
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    result = json.loads((tmp_path / "result.json").read_text())
    assert (tmp_path / "bag" / "metadata.yaml").is_file()
    argv = [f"--{k.replace('_', '-')}={v}" for k, v in trial.items()]
    reference = tmp_path / "swarm-launch"
    done = subprocess.run(
        ["swarm-launch", *argv, f"--domain-id={domain}", f"--log-dir={reference}"],
        capture_output=True,
        text=True,
        timeout=100,
    )
    assert done.returncode == 0, done.stderr[-3000:]
    expected = json.loads((reference / "result.json").read_text())
    timing = {"wall_s", "steps_per_s"}
    assert {k: v for k, v in result.items() if k not in timing} == {
        k: v for k, v in expected.items() if k not in timing
    }
