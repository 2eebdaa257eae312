"""Per-tick geometry of a batch of local views, shared by every mechanism.

All quantities are in each receiving robot's body frame. Links are grouped by receiving robot
(`LocalView.edge_robot` is ascending), so per-robot reductions are segment reductions:
sum_{e : edge_robot[e] = b} x_e and friends. Everything derived from a link alone (distance,
direction, bearing, cos and sin of the relative heading) is computed once per tick and shared.
Each robot's result depends on its own links only, never on the rest of the batch.

Per-link arrays are kept one-dimensional where the work is (x and y apart, one row per leader),
and rows are gathered with np.take: numpy is several times slower on (E, 2) fancy indexing
and on broadcasting (E, 1) against (E, L).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from swarm_robot.local_view import LocalView

_BEARING_STRIDE = 8.0
"""Key spacing between robots when sorting by (robot, bearing): more than 2 pi, rad."""


def length(vectors: np.ndarray) -> np.ndarray:
    """|v| for (..., 2) vectors (the same numbers as np.linalg.norm along the last axis)."""
    x, y = vectors[..., 0], vectors[..., 1]
    return np.sqrt(x * x + y * y)


def turned(
    x: np.ndarray, y: np.ndarray, c: np.ndarray, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(x', y') = R (x, y), R the rotation with cosine `c` and sine `s`: rel_heading turns a
    vector from the sender's frame into the receiver's."""
    return c * x - s * y, s * x + c * y


def wrap_turn(angle: np.ndarray) -> np.ndarray:
    """angle mod 2 pi for angles in [-2 pi, 2 pi] (the same numbers as np.mod)."""
    return angle + np.where(angle < 0, 2 * np.pi, np.where(angle >= 2 * np.pi, -2 * np.pi, 0.0))


@dataclass
class Neighbourhood:
    """Derived link geometry of one view: distances, bearings, segments and link pairs."""

    view: LocalView

    @property
    def robots(self) -> int:
        return self.view.robots

    @cached_property
    def x(self) -> np.ndarray:
        """(E,) m, forward offset of each neighbour."""
        return np.ascontiguousarray(self.view.rel_pos[:, 0])

    @cached_property
    def y(self) -> np.ndarray:
        """(E,) m, leftward offset of each neighbour."""
        return np.ascontiguousarray(self.view.rel_pos[:, 1])

    @cached_property
    def distance(self) -> np.ndarray:
        """(E,) m, |q_j - q_i|."""
        return np.sqrt(self.x * self.x + self.y * self.y)

    @cached_property
    def direction_xy(self) -> tuple[np.ndarray, np.ndarray]:
        """((E,), (E,)) the components of the unit vectors toward each neighbour."""
        d = self.distance
        near = d > 0
        return (
            np.divide(self.x, d, out=np.zeros_like(d), where=near),
            np.divide(self.y, d, out=np.zeros_like(d), where=near),
        )

    @cached_property
    def direction(self) -> np.ndarray:
        """(E, 2) unit vectors toward each neighbour."""
        return np.column_stack(self.direction_xy)

    @cached_property
    def bearing(self) -> np.ndarray:
        """(E,) rad in [0, 2 pi], direction of each neighbour (atan2 mod 2 pi)."""
        angle = np.arctan2(self.y, self.x)
        return angle + np.where(angle < 0, 2 * np.pi, 0.0)

    @cached_property
    def turn_cos(self) -> np.ndarray:
        """(E,) cos(rel_heading), for `turned`."""
        return np.cos(self.view.rel_heading)

    @cached_property
    def turn_sin(self) -> np.ndarray:
        """(E,) sin(rel_heading)."""
        return np.sin(self.view.rel_heading)

    @cached_property
    def count(self) -> np.ndarray:
        """(B,) number of neighbours of each robot."""
        return np.bincount(self.view.edge_robot, minlength=self.robots)

    @cached_property
    def start(self) -> np.ndarray:
        """(B,) index of each robot's first link."""
        return np.cumsum(self.count) - self.count

    @cached_property
    def _segments(self) -> tuple[np.ndarray | None, np.ndarray]:
        """(robots with links, or None if all have some; their first links), for reduceat."""
        has = self.count > 0
        if has.all():
            return None, self.start
        return has, self.start[has]

    def _reduce(
        self, ufunc: np.ufunc, values: np.ndarray, empty: float | int, axis: int = 0
    ) -> np.ndarray:
        """Per-robot ufunc.reduce of link values along `axis` (length E) -> B there, `empty`
        for robots without links."""
        has, first = self._segments
        if has is None and values.shape[axis]:
            return ufunc.reduceat(values, first, axis=axis)
        shape = list(values.shape)
        shape[axis] = self.robots
        out = np.full(shape, empty, dtype=values.dtype)
        if values.shape[axis]:
            np.moveaxis(out, axis, 0)[has] = np.moveaxis(
                ufunc.reduceat(values, first, axis=axis), axis, 0
            )
        return out

    def sum(self, values: np.ndarray, axis: int = 0) -> np.ndarray:
        """Per-robot sum of link values (E, ...) -> (B, ...), links along `axis`."""
        return self._reduce(np.add, np.asarray(values, dtype=float), 0.0, axis)

    def mean(self, values: np.ndarray) -> np.ndarray:
        """Per-robot mean of link values (E, ...) -> (B, ...); zero for robots alone."""
        total = self.sum(values)
        count = np.maximum(self.count, 1).reshape(-1, *([1] * (values.ndim - 1)))
        return total / count

    def min(self, values: np.ndarray, empty: float | int, axis: int = 0) -> np.ndarray:
        """Per-robot minimum of link values (E, ...) -> (B, ...); `empty` where none."""
        return self._reduce(np.minimum, values, empty, axis)

    def max(self, values: np.ndarray, empty: float | int, axis: int = 0) -> np.ndarray:
        """Per-robot maximum of link values (E, ...) -> (B, ...); `empty` where none."""
        return self._reduce(np.maximum, values, empty, axis)

    def spread(self, values: np.ndarray, axis: int = 0) -> np.ndarray:
        """Robot values (B along `axis`) -> E along `axis`: each link gets its robot's value."""
        return values.take(self.view.edge_robot, axis=axis)

    @cached_property
    def _by_id(self) -> tuple[np.ndarray, np.ndarray | None]:
        """(rank (E,) of each link's neighbour id among its robot's links, the links sorted by
        robot then id, or None when they already are, as every view's producer makes them)."""
        ids, robot = self.view.neighbour_id, self.view.edge_robot
        slot = np.arange(self.view.links) - self.spread(self.start)
        if ((ids[1:] > ids[:-1]) | (robot[1:] != robot[:-1])).all():
            return slot, None
        order = np.lexsort((ids, robot))
        rank = np.empty_like(slot)
        rank[order] = slot
        return rank, order

    def lowest(
        self, primary: np.ndarray, mask: np.ndarray, bound: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Per robot (and row), the link with the smallest `primary` among `mask`, ties broken
        by the smaller neighbour id (ids are unique per robot).

        primary, mask: (E,) or (K, E), links along the last axis; primary: integers in
        [0, bound) where mask. Returns (link, its primary), (B,) or (K, B); link = -1 (and the
        primary undefined) where no link qualifies. One minimum over the key
        primary * width + id rank gives both; int32 keys when they fit.
        """
        rank, order = self._by_id
        width = max(int(self.count.max(initial=0)), 1)
        dtype = np.int32 if bound * width <= np.iinfo(np.int32).max else np.int64
        big = np.iinfo(dtype).max
        key = primary.astype(dtype) * dtype(width)
        key += rank.astype(dtype)
        key[~mask] = big
        best = self.min(key, big, axis=-1)
        found = best < big
        link = self.start + best % width
        if order is not None:
            link = order[np.where(found, link, 0)]
        return np.where(found, link, -1), best // width

    @cached_property
    def by_bearing(self) -> np.ndarray:
        """(E,) link indices sorted by receiving robot, then by bearing, then by link index.

        Sorted by the float key robot * stride + bearing. Rounding is monotone, so the order is
        exact unless two keys coincide (equal or nearly equal bearings) or a bearing is nan
        (sorted last of all keys); then, rarely, by lexsort.
        """
        key = self.view.edge_robot * _BEARING_STRIDE + self.bearing
        order = np.argsort(key)
        ranked = key[order]
        if np.isnan(ranked[-1:]).any() or (ranked[1:] == ranked[:-1]).any():
            order = np.lexsort((self.bearing, self.view.edge_robot))
        return order

    @cached_property
    def next_by_bearing(self) -> np.ndarray:
        """(E,) for each link, the robot's next link counter-clockwise (itself if alone)."""
        order = self.by_bearing
        following = np.empty_like(order)
        following[:-1] = order[1:]
        has, first = self._segments
        last = first + (self.count if has is None else self.count[has]) - 1
        following[last] = order[first]
        out = np.empty_like(order)
        out[order] = following
        return out
