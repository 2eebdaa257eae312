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

import math
from dataclasses import dataclass

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel, segment_sum


@dataclass
class BoundaryState:
    """boundary, large: (B,) bool; gap: (B,) rad, widest open sector (2 pi when alone);
    left, right: (B,) link index of the neighbours bounding it (-1 if none), counter-clockwise
    from left to right; angle: (B,) rad, running average; closed_gap_mean: (B,) rad, mean
    angle of the sectors that are not open (nan if none)."""

    boundary: np.ndarray
    large: np.ndarray
    gap: np.ndarray
    left: np.ndarray
    right: np.ndarray
    angle: np.ndarray
    closed_gap_mean: np.ndarray


def detect(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> BoundaryState:
    """Boundary flags, boundary neighbours and the small-hole filter for every robot."""
    table, rows = view.heard.table_rows()
    return BoundaryState(
        *boundary_kernel(
            nb.start,
            nb.count,
            nb.x,
            nb.y,
            nb.bearing,
            nb.next_by_bearing,
            view.own.boundary_angle,
            table.boundary,
            table.boundary_angle,
            rows,
            p.open_angle,
            p.radio_range,
            p.angle_smoothing,
            p.small_hole_tolerance,
        )
    )


@kernel
def square_threshold(limit: float) -> float:
    """The least d with math.sqrt(d) >= limit, so that `d >= square_threshold(limit)` is
    `math.sqrt(d) >= limit` without the root (a correctly rounded sqrt is monotone)."""
    if not limit > 0.0:
        return 0.0 if limit <= 0.0 else limit
    square = limit * limit
    while math.sqrt(square) >= limit:
        square = np.nextafter(square, 0.0)
    while math.sqrt(square) < limit:
        square = np.nextafter(square, np.inf)
    return square


@kernel
def boundary_kernel(
    start: np.ndarray,
    count: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    bearing: np.ndarray,
    following: np.ndarray,
    own_angle: np.ndarray,
    heard_boundary: np.ndarray,
    heard_angle: np.ndarray,
    rows: np.ndarray,
    open_angle: float,
    radio_range: float,
    smoothing: float,
    tolerance: float,
) -> tuple:
    """The fields of BoundaryState, per robot over its links (`following`: next by bearing).

    The sector from link e to following[e] is open when e is alone, its angle exceeds
    `open_angle`, or the two neighbours are at least `radio_range` apart. The widest open
    sector (the first such link on ties) names left and right; its angle enters the running
    average with the boundary angles heard from left and right (own angle where they are not
    on a boundary).
    """
    robots = start.shape[0]
    boundary, large = np.zeros(robots, np.bool_), np.zeros(robots, np.bool_)
    gap, angle, closed_mean = np.empty(robots), np.empty(robots), np.empty(robots)
    left, right = np.full(robots, -1, np.int64), np.full(robots, -1, np.int64)
    closed_gap = np.empty(x.shape[0])
    apart = square_threshold(radio_range)
    links = x.shape[0]
    turn, is_open = np.empty(links), np.empty(links, np.bool_)
    full = 2 * np.pi
    for e in range(links):  # selects, no branch
        after = following[e]
        wrapped = bearing[after] - bearing[e]
        wrapped = wrapped - full if wrapped >= full else wrapped
        wrapped = wrapped + full if wrapped < 0 else wrapped
        alone = after == e
        turn[e] = full if alone else wrapped
        dx, dy = x[after] - x[e], y[after] - y[e]
        is_open[e] = alone | (turn[e] > open_angle) | (dx * dx + dy * dy >= apart)
        closed_gap[e] = 0.0 if is_open[e] else turn[e]
    for b in range(robots):
        first, n = start[b], count[b]
        widest, closed = -1.0, 0
        for e in range(first, first + n):
            if is_open[e] and turn[e] > widest:
                widest, left[b] = turn[e], e
            closed += not is_open[e]
        boundary[b] = widest >= 0 or n == 0
        gap[b] = 2 * np.pi if n == 0 else widest
        if left[b] >= 0:
            right[b] = following[left[b]]
        closed_mean[b] = segment_sum(closed_gap, first, n) / closed if closed > 0 else np.nan
        if not boundary[b]:
            angle[b] = np.pi
            continue
        own = own_angle[b]
        mixed = own
        for side in (left[b], right[b]):
            if side >= 0 and heard_boundary[rows[side]]:
                mixed += heard_angle[rows[side]]
            else:
                mixed += own
        angle[b] = smoothing * gap[b] + (1.0 - smoothing) * (mixed / 3.0)
        large[b] = angle[b] >= np.pi - tolerance
    return boundary, large, gap, left, right, angle, closed_mean
