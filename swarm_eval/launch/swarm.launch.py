"""A whole distributed run, as `swarm-launch` starts it, for `ros2 launch`.

    ros2 launch swarm_eval swarm.launch.py strategy:=all robots:=400 processes:=2 bag:=run_bag

Every option of swarm-launch is an argument of the same name (`--show-args` lists them); the
nodes, their order and their parameters come from swarm_eval.ros.launch_plan. The robots and the
evaluator start once the recorder records the ground truth (at once without `bag`); the
launch ends when the evaluator has written its result (log_dir/result.json), or when another
process fails before (its name and exit code are logged). Unlike
swarm-launch the run keeps the shell's ROS_DOMAIN_ID, so RViz2 or Foxglove on that domain see
it, unless `domain_id` is given.
"""

import os

from launch import LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
    SetEnvironmentVariable,
)
from launch.event_handlers import OnProcessExit, OnProcessIO
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from swarm_eval.ros.launch_plan import RECORDER_READY, launch_arguments, run_plan


def _once_recorder_is_ready(recorder: Node, actions: list) -> RegisterEventHandler:
    """`actions` run the first time the recorder logs RECORDER_READY."""
    started = []

    def on_output(event):
        if not started and RECORDER_READY in event.text.decode(errors="replace"):
            started.append(True)
            return actions
        return None

    return RegisterEventHandler(
        OnProcessIO(target_action=recorder, on_stdout=on_output, on_stderr=on_output)
    )


def _shutdown_on_exit(name: str, node: Node, result: str) -> RegisterEventHandler:
    """The launch ends when the evaluator exits (its result is written), or when another
    process fails before it (as swarm-launch, which then names that process)."""

    def on_exit(event, _context):
        if name == "evaluator":
            written = os.path.exists(result)
            message = f"result in {result}" if written else "the evaluator wrote no result"
            reason = "the evaluator ended"
        elif event.returncode != 0:
            message = f"{name} exited with code {event.returncode} before the end"
            reason = message
        else:
            return None  # the world ends by itself once the evaluator has reported
        return [
            LogInfo(msg=f"swarm.launch.py: {message}"),
            EmitEvent(event=Shutdown(reason=reason)),
        ]

    return RegisterEventHandler(OnProcessExit(target_action=node, on_exit=on_exit))


def _run(context):
    values = {a.name: LaunchConfiguration(a.name).perform(context) for a in launch_arguments()}
    plan = run_plan(values)
    nodes = {
        spec.name: Node(
            package=spec.package,
            executable=spec.executable,
            arguments=spec.arguments,
            additional_env=spec.env or None,
            output="screen",
        )
        for spec in plan.nodes
    }
    actions = []
    if plan.domain_id is not None:
        actions.append(SetEnvironmentVariable("ROS_DOMAIN_ID", str(plan.domain_id)))
    actions += [_shutdown_on_exit(name, node, str(plan.result)) for name, node in nodes.items()]
    first = [name for name in ("world", "recorder") if name in nodes]
    later = [node for name, node in nodes.items() if name not in first]
    actions += [nodes[name] for name in first]
    if "recorder" in nodes:
        actions.append(_once_recorder_is_ready(nodes["recorder"], later))
    else:
        actions += later
    return actions


def generate_launch_description() -> LaunchDescription:
    """The launch arguments (swarm-launch's options) and the run they describe."""
    arguments = [
        DeclareLaunchArgument(a.name, default_value="", description=a.description)
        for a in launch_arguments()
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=_run)])
