"""The nodes of `ros2 launch swarm_eval swarm.launch.py`: swarm-launch's plan, from its arguments.

The launch file (launch/swarm.launch.py) is a thin adapter: it declares `launch_arguments()`,
one per option of swarm-launch under the option's Python name (`failure_rate`, `params_file`,
`realtime:=true`, `set:="weight_tension=4.0 weight_help=1"`, ...), and turns `run_plan` into
launch_ros Nodes. The processes, their order and their parameters are swarm_eval.ros.launch.plan's,
so `ros2 launch swarm_eval swarm.launch.py strategy:=all robots:=400 processes:=2 bag:=B`
starts exactly what `swarm-launch --strategy all --robots 400 --processes 2 --bag B` starts.
An empty argument means swarm-launch's default.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

from swarm_eval.ros import launch
from swarm_robot import topics
from swarm_world.scenario import ConfigError

EXECUTABLE_PACKAGES = {
    "world": "swarm_world",
    "ideal_world": "swarm_world",
    "robots": "swarm_robot",
    "recorder": "swarm_eval",
    "evaluator": "swarm_eval",
}
"""The package of each executable that swarm-launch starts (`ros2 run <package> <exe>`)."""
RECORDER_READY = f"recording {topics.GROUND_TRUTH}"
"""The recorder's log line after which the robots may start (the bag then holds tick 0)."""
TRUE = ("true", "1", "yes", "on")


@dataclass(frozen=True)
class LaunchArgument:
    """A launch argument: the swarm-launch option `--<name with dashes>`."""

    name: str
    description: str


@dataclass(frozen=True)
class NodeSpec:
    """One process of the run: `ros2 run <package> <executable> <arguments...>`."""

    name: str
    package: str
    executable: str
    arguments: list[str]
    env: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class RunPlan:
    """The nodes in start order, the params file they share, where the evaluator writes its
    result, and the ROS_DOMAIN_ID to set (None: keep the caller's)."""

    nodes: list[NodeSpec]
    params: Path
    result: Path
    domain_id: int | None


def _options() -> list[argparse.Action]:
    return [a for a in launch.parser()._actions if a.option_strings and a.dest != "help"]


def launch_arguments() -> list[LaunchArgument]:
    """One launch argument per option of swarm-launch, described by its help and default."""
    found = []
    for action in _options():
        text = action.help or action.dest
        if action.dest == "domain_id":
            text = "ROS_DOMAIN_ID of the run (default: the shell's, unlike swarm-launch)"
        if action.choices:
            text += f"; one of {', '.join(map(str, action.choices))}"
        if isinstance(action, argparse._StoreTrueAction):
            text += "; true or false"
        if isinstance(action, argparse._AppendAction):
            text += "; several separated by spaces"
        if action.default not in (None, False, []) and "default" not in text:
            text += f"; default {action.default}"
        found.append(LaunchArgument(action.dest, text))
    return found


def swarm_launch_argv(values: dict[str, str]) -> list[str]:
    """The swarm-launch command line (without the program) of the launch arguments' values."""
    argv = []
    for action in _options():
        value = values.get(action.dest, "").strip()
        option = action.option_strings[-1]
        if not value:
            continue
        if isinstance(action, argparse._StoreTrueAction):
            argv += [option] if value.lower() in TRUE else []
        elif isinstance(action, argparse._AppendAction):
            argv += [part for item in value.split() for part in (option, item)]
        else:
            argv += [option, value]
    return argv


def run_plan(values: dict[str, str]) -> RunPlan:
    """The run of the launch arguments' values: writes its params file (into log_dir, default
    a new temporary directory) as swarm-launch does and returns the nodes to start.

    Bad values raise ConfigError with swarm-launch's message.
    """
    parser = launch.parser()
    parser.exit_on_error = False
    try:
        args = parser.parse_args(swarm_launch_argv(values))
    except argparse.ArgumentError as error:
        raise ConfigError(error.argument_name or "arguments", error.message) from error
    shared = launch.shared_parameters(args)
    log_dir, result, params = launch.prepare(args, shared)
    nodes = [
        NodeSpec(p.name, EXECUTABLE_PACKAGES[p.argv[0]], p.argv[0], p.argv[1:], p.extra_env)
        for p in launch.plan(args, shared, params, log_dir, result)
    ]
    return RunPlan(nodes, params, result, args.domain_id)
