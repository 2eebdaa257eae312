"""visualization_msgs/MarkerArray of the swarm for RViz or Foxglove (frame `world`), serialized.

Robots are spheres to scale (leaders blue, robots on a large boundary orange, others grey),
communication links thin grey lines. The array is written by swarm_robot.cdr from the
positions as they are (one numpy pass, not a Point object per robot and link end).
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from visualization_msgs.msg import Marker

from swarm_robot import cdr
from swarm_world.world import GroundTruth

FRAME = "world"
GREY = (0.35, 0.35, 0.35, 1.0)
ORANGE = (0.9, 0.45, 0.0, 1.0)
BLUE = (0.0, 0.3, 0.9, 1.0)
LINK = (0.6, 0.6, 0.6, 0.5)
"""Colours, (r, g, b, a)."""


def points(xy: np.ndarray) -> np.ndarray:
    """(k, 2) positions, m, as the (k, 3) values of k Points (z = 0)."""
    return np.column_stack((xy, np.zeros(len(xy))))


def swarm_markers(
    truth: GroundTruth,
    links: tuple[np.ndarray, np.ndarray],
    boundary: np.ndarray,
    when: Time,
    robot_radius: float,
) -> bytes:
    """Robots and links of one tick, a serialized MarkerArray; `links` index truth.ids,
    `boundary` (m,) bool."""
    common = {
        "header.frame_id": FRAME,
        "header.stamp.sec": when.sec,
        "header.stamp.nanosec": when.nanosec,
        "action": Marker.ADD,
        "pose.orientation.w": 1.0,
    }
    leader = np.isin(truth.ids, truth.leader_ids)[:, None]
    size = 2 * robot_radius
    robots = {
        **common,
        "ns": "robots",
        "id": 0,
        "type": Marker.SPHERE_LIST,
        **{f"scale.{axis}": size for axis in "xyz"},
        "points": points(truth.positions),
        "colors": np.where(leader, BLUE, np.where(boundary[:, None], ORANGE, GREY)),
    }
    receiver, sender = links
    once = receiver < sender
    ends = np.empty((2 * int(once.sum()), 2))
    ends[0::2], ends[1::2] = truth.positions[receiver[once]], truth.positions[sender[once]]
    edges = {
        **common,
        "ns": "links",
        "id": 1,
        "type": Marker.LINE_LIST,
        "scale.x": 0.01,
        **{f"color.{c}": value for c, value in zip("rgba", LINK, strict=True)},
        "points": points(ends),
    }
    return cdr.encode_sequence(Marker, [robots, edges])
