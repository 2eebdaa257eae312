"""visualization_msgs/MarkerArray of the swarm for RViz or Foxglove (frame `world`).

Robots are spheres to scale (leaders blue, robots on a large boundary orange, others grey),
communication links thin grey lines.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from swarm_world.world import GroundTruth

FRAME = "world"
GREY = ColorRGBA(r=0.35, g=0.35, b=0.35, a=1.0)
ORANGE = ColorRGBA(r=0.9, g=0.45, b=0.0, a=1.0)
BLUE = ColorRGBA(r=0.0, g=0.3, b=0.9, a=1.0)
LINK = ColorRGBA(r=0.6, g=0.6, b=0.6, a=0.5)


def points(xy: np.ndarray) -> list[Point]:
    """(k, 2) positions, m, as k Points (z = 0)."""
    return [Point(x=x, y=y) for x, y in xy.tolist()]


def swarm_markers(
    truth: GroundTruth,
    links: tuple[np.ndarray, np.ndarray],
    boundary: np.ndarray,
    when: Time,
    robot_radius: float,
) -> MarkerArray:
    """Robots and links of one tick; `links` index truth.ids, `boundary` (m,) bool."""
    robots = Marker(ns="robots", id=0, type=Marker.SPHERE_LIST, action=Marker.ADD)
    robots.header.frame_id, robots.header.stamp = FRAME, when
    robots.pose.orientation.w = 1.0
    robots.scale.x = robots.scale.y = robots.scale.z = 2 * robot_radius
    robots.points = points(truth.positions)
    leader = np.isin(truth.ids, truth.leader_ids)
    robots.colors = [
        BLUE if lead else ORANGE if edge else GREY
        for lead, edge in zip(leader.tolist(), boundary.tolist(), strict=True)
    ]

    receiver, sender = links
    once = receiver < sender
    ends = np.empty((2 * int(once.sum()), 2))
    ends[0::2], ends[1::2] = truth.positions[receiver[once]], truth.positions[sender[once]]
    edges = Marker(ns="links", id=1, type=Marker.LINE_LIST, action=Marker.ADD)
    edges.header.frame_id, edges.header.stamp = FRAME, when
    edges.pose.orientation.w = 1.0
    edges.scale.x = 0.01
    edges.color = LINK
    edges.points = points(ends)
    return MarkerArray(markers=[robots, edges])
