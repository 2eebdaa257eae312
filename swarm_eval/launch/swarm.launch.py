"""A whole distributed run, as `swarm-launch` starts it, for `ros2 launch`.

    ros2 launch swarm_eval swarm.launch.py strategy:=all robots:=400 processes:=2 bag:=run_bag

Every option of swarm-launch is an argument of the same name (`--show-args` lists them); the
nodes, their order and their parameters come from swarm_eval.launch_plan. The robots and the
evaluator start once the recorder records the ground truth (at once without `bag`); the
launch ends when the evaluator has written its result (log_dir/result.json). Unlike
swarm-launch the run keeps the shell's ROS_DOMAIN_ID, so RViz2 or Foxglove on that domain see
it, unless `domain_id` is given.
"""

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

from swarm_eval.launch_plan import RECORDER_READY, launch_arguments, run_plan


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
    evaluator = nodes["evaluator"]
    actions = (
        []
        if plan.domain_id is None
        else [SetEnvironmentVariable("ROS_DOMAIN_ID", str(plan.domain_id))]
    )
    actions.append(
        RegisterEventHandler(
            OnProcessExit(
                target_action=evaluator,
                on_exit=[
                    LogInfo(msg=f"swarm.launch.py: result in {plan.result}"),
                    EmitEvent(event=Shutdown(reason="the evaluator reported")),
                ],
            )
        )
    )
    first = ["world", "recorder"] if "recorder" in nodes else ["world"]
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
