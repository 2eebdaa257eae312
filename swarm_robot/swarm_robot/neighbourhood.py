"""Per-tick geometry of a batch of local views, shared by every mechanism.

All quantities are in each receiving robot's body frame. Links are grouped by receiving robot
(`LocalView.edge_robot` is ascending), so per-robot reductions are segment reductions:
sum_{e : edge_robot[e] = b} x_e and friends.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from swarm_robot.local_view import LocalView


def rotate(vectors: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """R(angle) v for vectors (..., 2), angles broadcastable to (...): sender to receiver frame."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = vectors[..., 0], vectors[..., 1]
    return np.stack((c * x - s * y, s * x + c * y), axis=-1)


def unit(vectors: np.ndarray) -> np.ndarray:
    """v / |v| for (..., 2) vectors; zero vectors stay zero."""
    norm = np.linalg.norm(vectors, axis=-1, keepdims=True)
    return np.divide(vectors, norm, out=np.zeros_like(vectors), where=norm > 0)


def at(
    values: np.ndarray, link: np.ndarray, fill: float | int = 0, column: np.ndarray | None = None
) -> np.ndarray:
    """values[link] (or values[link, column]) for link indices, `fill` where link = -1, also
    when there are no links at all (E = 0)."""
    pad = np.full((1, *values.shape[1:]), fill, dtype=values.dtype)
    padded = np.concatenate((values, pad))
    return padded[link] if column is None else padded[link, column]


@dataclass
class Neighbourhood:
    """Derived link geometry of one view: distances, bearings, segments and link pairs."""

    view: LocalView

    @property
    def robots(self) -> int:
        return self.view.robots

    @cached_property
    def distance(self) -> np.ndarray:
        """(E,) m, |q_j - q_i|."""
        return np.linalg.norm(self.view.rel_pos, axis=1)

    @cached_property
    def direction(self) -> np.ndarray:
        """(E, 2) unit vectors toward each neighbour."""
        return unit(self.view.rel_pos)

    @cached_property
    def bearing(self) -> np.ndarray:
        """(E,) rad in [0, 2 pi), direction of each neighbour."""
        return np.mod(np.arctan2(self.view.rel_pos[:, 1], self.view.rel_pos[:, 0]), 2 * np.pi)

    @cached_property
    def count(self) -> np.ndarray:
        """(B,) number of neighbours of each robot."""
        return np.bincount(self.view.edge_robot, minlength=self.robots)

    @cached_property
    def start(self) -> np.ndarray:
        """(B,) index of each robot's first link."""
        return np.concatenate(([0], np.cumsum(self.count)[:-1]))

    def _reduce(self, ufunc: np.ufunc, values: np.ndarray, empty: float | int) -> np.ndarray:
        """Per-robot ufunc.reduce of link values (E, ...) -> (B, ...), `empty` for no links."""
        out = np.full((self.robots, *values.shape[1:]), empty, dtype=values.dtype)
        has = self.count > 0
        if values.shape[0]:
            out[has] = ufunc.reduceat(values, self.start[has], axis=0)
        return out

    def sum(self, values: np.ndarray) -> np.ndarray:
        """Per-robot sum of link values (E, ...) -> (B, ...)."""
        return self._reduce(np.add, np.asarray(values, dtype=float), 0.0)

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Per-robot mean of link values (E, ...) -> (B, ...); zero for robots alone."""
        total = self.sum(values)
        count = np.maximum(self.count, 1).reshape(-1, *([1] * (values.ndim - 1)))
        return total / count

    def min(self, values: np.ndarray, empty: float | int) -> np.ndarray:
        """Per-robot minimum of link values (E, ...) -> (B, ...); `empty` where none."""
        return self._reduce(np.minimum, values, empty)

    def max(self, values: np.ndarray, empty: float | int) -> np.ndarray:
        """Per-robot maximum of link values (E, ...) -> (B, ...); `empty` where none."""
        return self._reduce(np.maximum, values, empty)

    @cached_property
    def slot(self) -> np.ndarray:
        """(E,) position of each link within its robot's links."""
        return np.arange(self.view.links) - self.start[self.view.edge_robot]

    def padded(self, values: np.ndarray, fill: float) -> np.ndarray:
        """Link values (E, ...) laid out per robot as (B, K, ...), K = most neighbours."""
        width = int(self.count.max(initial=0))
        out = np.full((self.robots, width, *values.shape[1:]), fill, dtype=values.dtype)
        out[self.view.edge_robot, self.slot] = values
        return out

    def argmin(self, key: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Per robot and column, the link with the smallest integer key among `mask`.

        key, mask: (E, K); keys must be unique per robot and column (tie-break by neighbour id
        before calling). Returns (B, K) link indices, -1 where no link qualifies.
        """
        big = np.iinfo(np.int64).max
        masked = np.where(mask, key, big)
        best = self.min(masked, big)
        hit = mask & (masked == best[self.view.edge_robot])
        link, column = np.nonzero(hit)
        out = np.full(best.shape, -1, np.int64)
        out[self.view.edge_robot[link], column] = link
        return out

    def tie_key(self, primary: np.ndarray) -> np.ndarray:
        """Integer key (E, ...) ordering links by `primary` (non-negative ints), then by id."""
        span = np.int64(self.view.neighbour_id.max(initial=0)) + 1
        ids = self.view.neighbour_id.astype(np.int64).reshape(-1, *([1] * (primary.ndim - 1)))
        return primary.astype(np.int64) * span + ids

    @cached_property
    def by_bearing(self) -> np.ndarray:
        """(E,) link indices sorted by receiving robot, then by bearing."""
        order = np.argsort(self.padded(self.bearing, np.inf), axis=1, kind="stable")
        links = self.padded(np.arange(self.view.links), -1)
        ranked = np.take_along_axis(links, order, axis=1)
        return ranked[ranked >= 0]

    @cached_property
    def next_by_bearing(self) -> np.ndarray:
        """(E,) for each link, the robot's next link counter-clockwise (itself if alone)."""
        order = self.by_bearing
        position = np.arange(order.size)
        robot = self.view.edge_robot[order]
        last = self.start[robot] + self.count[robot] - 1
        following = np.where(position == last, self.start[robot], position + 1)
        out = np.empty_like(order)
        out[order] = order[following]
        return out
