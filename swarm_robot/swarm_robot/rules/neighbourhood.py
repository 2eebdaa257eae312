"""Per-tick geometry of a batch of local views, shared by every mechanism, and the building
blocks of the compiled kernels.

All quantities are in each receiving robot's body frame. Links are grouped by receiving robot
(`LocalView.edge_robot` is ascending): robot b owns the segment of links
start[b] .. start[b] + count[b] - 1, and a kernel loops per robot over its own segment, so
each robot's result depends on its own links only, never on the rest of the batch.
Everything derived from a link alone (distance, bearing, cos and sin of the relative heading)
is computed once per tick and shared.

Per-robot sums are `segment_sum`: the exact order of numpy's np.add.reduceat (the first link,
plus the pairwise sum of the rest), so the compiled rules give the same bits as the numpy
rules they replace. The bearing is numpy's arctan2, which on AVX-512 machines differs from
libm's atan2 (the one a kernel would call) in the last bit for some angles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numba import njit

from swarm_robot.local_view import LocalView

kernel = njit(cache=True, error_model="numpy")
"""The decorator of every compiled rule: compiled once and cached next to the source
(__pycache__), with numpy's semantics for a division by zero (inf or nan, no exception).
With NUMBA_DISABLE_JIT=1 the decorated functions run as plain Python."""

_PAIRWISE_BLOCK = 128
"""numpy's PW_BLOCKSIZE: pairwise summation splits runs longer than this."""


@kernel
def pairwise_sum(values: np.ndarray, first: int, n: int) -> float:
    """sum(values[first : first + n]) in the order of numpy's pairwise summation."""
    if n < 8:
        total = 0.0
        for i in range(first, first + n):
            total += values[i]
        return total
    if n <= _PAIRWISE_BLOCK:
        r0, r1, r2, r3 = values[first], values[first + 1], values[first + 2], values[first + 3]
        r4, r5, r6, r7 = values[first + 4], values[first + 5], values[first + 6], values[first + 7]
        i = 8
        while i < n - n % 8:
            k = first + i
            r0 += values[k]
            r1 += values[k + 1]
            r2 += values[k + 2]
            r3 += values[k + 3]
            r4 += values[k + 4]
            r5 += values[k + 5]
            r6 += values[k + 6]
            r7 += values[k + 7]
            i += 8
        total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
        while i < n:
            total += values[first + i]
            i += 1
        return total
    half = n // 2
    half -= half % 8
    return pairwise_sum(values, first, half) + pairwise_sum(values, first + half, n - half)


@kernel
def segment_sum(values: np.ndarray, first: int, n: int) -> float:
    """sum(values[first : first + n]) exactly as np.add.reduceat sums a segment; 0 if n = 0."""
    if n == 0:
        return 0.0
    return values[first] + pairwise_sum(values, first + 1, n - 1)


@kernel
def unit_component(component: float, distance: float) -> float:
    """component / distance, 0 for a neighbour at distance 0 (a unit vector's component)."""
    return component / distance if distance > 0 else 0.0


@kernel
def segments(edge_robot: np.ndarray, robots: int) -> tuple[np.ndarray, np.ndarray]:
    """((B,) first link, (B,) number of links) of each robot, from ascending `edge_robot`."""
    start = np.empty(robots, np.int64)
    robot = 0
    for e in range(edge_robot.shape[0]):
        while robot <= edge_robot[e]:  # robots up to e's own start at e
            start[robot] = e
            robot += 1
    start[robot:] = edge_robot.shape[0]
    count = np.empty(robots, np.int64)
    count[:-1] = start[1:] - start[:-1]
    count[-1:] = edge_robot.shape[0] - start[-1:]
    return start, count


_ORDER_BUCKETS = 128
"""The bins of `by_value`."""

_ORDER_BLOCK = 1024
"""Links ordered at a time by `link_geometry`: their results stay in the first-level cache."""


@kernel
def by_value(values: np.ndarray, first: int, n: int, low: float, high: float) -> np.ndarray:
    """(n,) the indices first .. first + n - 1 of `values` by bin of [low, high] (a counting
    sort into _ORDER_BUCKETS bins; nan and values below in the first bin, above in the last).

    libm's cos and sin branch on the range of their argument; called on arguments in this
    order, rather than at random, their branches predict well (the values are the same)."""
    bucket = np.empty(n, np.int64)
    place = np.zeros(_ORDER_BUCKETS + 1, np.int64)
    scale = _ORDER_BUCKETS / (high - low)
    for i in range(n):
        v = (values[first + i] - low) * scale
        v = v if v > 0.0 else 0.0
        bucket[i] = int(v if v < _ORDER_BUCKETS - 1 else _ORDER_BUCKETS - 1)
        place[bucket[i] + 1] += 1
    for k in range(1, _ORDER_BUCKETS + 1):
        place[k] += place[k - 1]
    order = np.empty(n, np.int64)
    for i in range(n):
        order[place[bucket[i]]] = first + i
        place[bucket[i]] += 1
    return order


@kernel
def link_geometry(
    rel_pos: np.ndarray, rel_heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(x, y, |q|, cos(rel_heading), sin(rel_heading)), each (E,), of the links."""
    links = rel_pos.shape[0]
    x, y, distance = np.empty(links), np.empty(links), np.empty(links)
    turn_cos, turn_sin = np.empty(links), np.empty(links)
    for e in range(links):
        x[e], y[e] = rel_pos[e, 0], rel_pos[e, 1]
        distance[e] = math.sqrt(x[e] * x[e] + y[e] * y[e])
    for first in range(0, links, _ORDER_BLOCK):
        n = min(_ORDER_BLOCK, links - first)
        for e in by_value(rel_heading, first, n, -np.pi, np.pi):
            turn_cos[e], turn_sin[e] = math.cos(rel_heading[e]), math.sin(rel_heading[e])
    return x, y, distance, turn_cos, turn_sin


@kernel
def full_turn(angle: np.ndarray) -> np.ndarray:
    """`angle` (E,) rad in [-pi, pi], turned into [0, 2 pi] in place (+ 2 pi where negative)."""
    for e in range(angle.shape[0]):
        angle[e] += 2 * np.pi if angle[e] < 0 else 0.0
    return angle


@kernel
def next_by_bearing(bearing: np.ndarray, start: np.ndarray, count: np.ndarray) -> np.ndarray:
    """(E,) for each link, the robot's next link counter-clockwise (itself if alone).

    Each robot's links are ordered by bearing, nan last, equal bearings in the order of their
    links (a stable sort): a link's place is the number of links before it in that order,
    counted without a branch for four links at a time (as gabriel_kernel does).
    """
    links = bearing.shape[0]
    key = np.empty(links)
    for e in range(links):
        key[e] = np.inf if math.isnan(bearing[e]) else bearing[e]
    following = np.empty(links, np.int64)
    order = np.empty(links, np.int64)
    for b in range(start.shape[0]):
        first, last = start[b], start[b] + count[b]
        for n0 in range(first, last, 4):  # links n0..n3; past the last, the last link again
            n1, n2, n3 = min(n0 + 1, last - 1), min(n0 + 2, last - 1), min(n0 + 3, last - 1)
            k0, k1, k2, k3 = key[n0], key[n1], key[n2], key[n3]
            p0 = p1 = p2 = p3 = first
            for w in range(first, last):
                kw = key[w]
                p0 += (kw < k0) | ((kw == k0) & (w < n0))
                p1 += (kw < k1) | ((kw == k1) & (w < n1))
                p2 += (kw < k2) | ((kw == k2) & (w < n2))
                p3 += (kw < k3) | ((kw == k3) & (w < n3))
            order[p0], order[p1], order[p2], order[p3] = n0, n1, n2, n3
        for k in range(first, last - 1):
            following[order[k]] = order[k + 1]
        if last > first:
            following[order[last - 1]] = order[first]
    return following


ID_SPAN = 1 << 32
"""Neighbour ids are in [0, ID_SPAN): see `hop_key`."""
NO_KEY = int(np.iinfo(np.int64).max)
"""Above every `hop_key`: the key of no choice yet."""


@kernel
def hop_key(hops: int, neighbour: int) -> int:
    """hops * ID_SPAN + neighbour: keys order as (hops, neighbour id) pairs, so the lowest key
    is the minimum-hop choice with the tie-break of every such choice, the smaller id."""
    return hops * ID_SPAN + neighbour


@dataclass
class Neighbourhood:
    """Derived link geometry of one view: distances, bearings, segments, bearing order."""

    view: LocalView

    @property
    def robots(self) -> int:
        return self.view.robots

    @cached_property
    def _geometry(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return link_geometry(self.view.rel_pos, self.view.rel_heading)

    @property
    def x(self) -> np.ndarray:
        """(E,) m, forward offset of each neighbour."""
        return self._geometry[0]

    @property
    def y(self) -> np.ndarray:
        """(E,) m, leftward offset of each neighbour."""
        return self._geometry[1]

    @property
    def distance(self) -> np.ndarray:
        """(E,) m, |q_j - q_i|."""
        return self._geometry[2]

    @property
    def turn_cos(self) -> np.ndarray:
        """(E,) cos(rel_heading): rel_heading turns a vector from the sender's frame into the
        receiver's, (x', y') = (c x - s y, s x + c y)."""
        return self._geometry[3]

    @property
    def turn_sin(self) -> np.ndarray:
        """(E,) sin(rel_heading)."""
        return self._geometry[4]

    @cached_property
    def bearing(self) -> np.ndarray:
        """(E,) rad in [0, 2 pi], direction of each neighbour (atan2 mod 2 pi)."""
        return full_turn(np.arctan2(self.y, self.x))

    @cached_property
    def _segments(self) -> tuple[np.ndarray, np.ndarray]:
        return segments(self.view.edge_robot, self.robots)

    @property
    def start(self) -> np.ndarray:
        """(B,) index of each robot's first link."""
        return self._segments[0]

    @property
    def count(self) -> np.ndarray:
        """(B,) number of neighbours of each robot."""
        return self._segments[1]

    @cached_property
    def next_by_bearing(self) -> np.ndarray:
        """(E,) for each link, the robot's next link counter-clockwise (itself if alone)."""
        return next_by_bearing(self.bearing, self.start, self.count)
