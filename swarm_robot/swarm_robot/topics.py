"""The topic contract between a world (simulated, or a bridge to real r-ones) and the robots.

    /swarm/join                 swarm_msgs/Join              robots -> world (transient local)
    /swarm/<name>/views         swarm_msgs/LocalViewBatch    world -> batch process
    /swarm/commands             swarm_msgs/CommandBatch      batch processes -> world
    /robot_<id>/local_view      swarm_msgs/LocalView         world -> one robot node
    /robot_<id>/command         swarm_msgs/RobotCommand      one robot node -> world
    /swarm/ground_truth         swarm_msgs/GroundTruth       world -> evaluator, recorder
    /swarm/failures             swarm_msgs/FailureEvent      world -> anyone
    /swarm/disconnection        swarm_msgs/DisconnectionReport  evaluator -> world, launcher
    /swarm/markers              visualization_msgs/MarkerArray  world -> RViz / Foxglove
    /clock                      rosgraph_msgs/Clock          world -> everyone (use_sim_time)

All are reliable; views and commands keep a short history on the publisher (a lockstep
world waits for every answer) and a deeper one on the subscriber (INBOX, against floods),
ground truth a long one (the evaluator must see every tick).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

JOIN = "/swarm/join"
COMMANDS = "/swarm/commands"
GROUND_TRUTH = "/swarm/ground_truth"
FAILURES = "/swarm/failures"
DISCONNECTION = "/swarm/disconnection"
MARKERS = "/swarm/markers"


def batch_views(name: str) -> str:
    return f"/swarm/{name}/views"


def robot_views(robot_id: int) -> str:
    return f"/robot_{robot_id}/local_view"


def robot_command(robot_id: int) -> str:
    return f"/robot_{robot_id}/command"


def reliable(depth: int) -> QoSProfile:
    """Reliable, volatile, keep the last `depth` messages."""
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        durability=DurabilityPolicy.VOLATILE,
    )


def latched(depth: int = 100) -> QoSProfile:
    """Reliable and transient local: late joiners receive the last `depth` messages."""
    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE,
        history=HistoryPolicy.KEEP_LAST,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


STREAM = reliable(10)
"""Views and commands (publishers)."""

INBOX = reliable(200)
"""Subscriptions to views and commands: anyone on the domain can publish on them, and a
subscription's history is shared by all its publishers, so it is deep enough that a flood of
cheaply dropped messages (swarm_robot.drops) does not push the one real message of a tick out
before the callback reaches it."""

TRUTH = reliable(1000)
"""Ground truth and failure events."""
