"""Boundary detection after McLurkin and Demaine (IROS 2009), with the small-hole test.

A robot sorts its neighbours by bearing. The sector between two bearing-consecutive
neighbours u, v is *open* when its angle exceeds `open_angle` or when u and v are not
neighbours of each other (|q_u - q_v| >= range, judged from their relative positions). A robot
with an open sector is on a boundary; the widest open sector names its two boundary neighbours.

Walking a boundary of k robots, the open-sector angles average pi + 2 pi / k on the exterior
and pi - 2 pi / k around a hole. Each boundary robot keeps a running average along the boundary,

    a_r <- s * gap_r + (1 - s) * (a_r + a_u + a_v) / 3,

and its boundary counts as *large* unless a_r < pi - tolerance (a small hole, which the
thickness and density mechanisms ignore).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_robot.local_view import LocalView, at
from swarm_robot.neighbourhood import Neighbourhood, wrap_turn
from swarm_robot.params import ControllerParams


@dataclass
class BoundaryState:
    """boundary, large: (B,) bool; gap: (B,) rad, widest open sector (2 pi when alone);
    left, right: (B,) link index of the neighbours bounding it (-1 if none), counter-clockwise
    from left to right; angle: (B,) rad, running average; closed_gap_mean: (B,) rad, mean
    angle of the sectors that are not open (nan if none); sector_gap: (E,) rad, the sector
    starting at each link; sector_open: (E,) bool."""

    boundary: np.ndarray
    large: np.ndarray
    gap: np.ndarray
    left: np.ndarray
    right: np.ndarray
    angle: np.ndarray
    closed_gap_mean: np.ndarray
    sector_gap: np.ndarray
    sector_open: np.ndarray


def sectors(
    view: LocalView, nb: Neighbourhood, p: ControllerParams
) -> tuple[np.ndarray, np.ndarray]:
    """(E,) angle of the sector from each link to the next counter-clockwise, and if it is open."""
    following = nb.next_by_bearing
    alone = following == np.arange(view.links)
    gap = np.where(alone, 2 * np.pi, wrap_turn(nb.bearing[following] - nb.bearing))
    dx, dy = nb.x[following] - nb.x, nb.y[following] - nb.y
    apart = np.sqrt(dx * dx + dy * dy) >= p.radio_range
    return gap, alone | (gap > p.open_angle) | apart


def detect(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> BoundaryState:
    """Boundary flags, boundary neighbours and the small-hole filter for every robot."""
    gap, is_open = sectors(view, nb, p)
    open_gap = np.where(is_open, gap, -1.0)
    widest = nb.max(open_gap, -1.0)
    lonely = nb.count == 0
    boundary = (widest >= 0) | lonely
    links = np.arange(view.links)
    best = is_open & (open_gap == nb.spread(widest))
    left = nb.min(np.where(best, links, view.links), view.links)
    left = np.where(left < view.links, left, -1)
    right = at(nb.next_by_bearing, left, -1)
    widest = np.where(lonely, 2 * np.pi, widest)

    closed_count = nb.sum((~is_open).astype(float))
    closed_total = nb.sum(np.where(is_open, 0.0, gap))
    closed = np.where(closed_count > 0, closed_total / np.maximum(closed_count, 1), np.nan)

    angle = running_angle(view, p, boundary, widest, left, right)
    large = boundary & (angle >= np.pi - p.small_hole_tolerance)
    return BoundaryState(boundary, large, widest, left, right, angle, closed, gap, is_open)


def running_angle(
    view: LocalView,
    p: ControllerParams,
    boundary: np.ndarray,
    gap: np.ndarray,
    left: np.ndarray,
    right: np.ndarray,
) -> np.ndarray:
    """(B,) rad, the boundary's average open-sector angle propagated along the boundary."""
    own = view.own.boundary_angle
    usable, angle = view.heard.at(("boundary", "boundary_angle"), np.stack((left, right)), (0, 0))
    heard = np.where(usable, angle, own)
    mixed = (own + heard[0] + heard[1]) / 3.0
    updated = p.angle_smoothing * gap + (1.0 - p.angle_smoothing) * mixed
    return np.where(boundary, updated, np.pi)
