"""What a robot's rules may see (`LocalView`) and what a robot tells its neighbours (`Broadcast`).

A real r-one senses, for each neighbour in radio range and line of sight, the neighbour's id,
its position in the robot's own body frame (x forward, y left, metres) and its heading relative
to the robot's own (radians), and it hears the public variables that neighbour broadcast on
the previous tick. It knows its own odometry and whether it is a leader. Nothing else enters
the rules: there is no shared frame, no world state and no list of all robots.

Everything is batched. A view holds B robots and E directed links; link e is heard by robot
`edge_robot[e]`, and links are sorted by receiving robot. One robot is a batch of size 1.
Vectors inside a broadcast are in the *sender's* body frame; rules rotate them by
`rel_heading` into their own frame.

What a link hears is usually one row of a table of broadcasts (each neighbour's broadcast once,
heard on all its links): `Heard` is such a per-link Broadcast that gathers a field from the
table only when it is read, and the rules' kernels read link e's field straight from the
table at row rows[e] (`table_rows`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

import numpy as np
from numba import njit

HOPS_UNKNOWN = int(np.iinfo(np.int32).max)
"""Hop count of a robot that has not heard of the leader or boundary (also on the wire)."""


@njit(cache=True)
def _finite_rows(values: np.ndarray, ok: np.ndarray) -> None:
    """ok[i] &= the sum of row i of the floats `values` (n, k) is finite. Each row is summed
    left to right, a column of all rows at a time (so that different rows' additions overlap)."""
    total = np.zeros(values.shape[0])
    for j in range(values.shape[1]):
        for i in range(values.shape[0]):
            total[i] += values[i, j]
    for i in range(values.shape[0]):
        ok[i] &= np.isfinite(total[i])


@njit(cache=True)
def _nonnegative_rows(values: np.ndarray, ok: np.ndarray) -> None:
    """ok[i] &= no entry of row i of the integers `values` (n, k) is negative."""
    for i in range(values.shape[0]):
        for j in range(values.shape[1]):
            ok[i] &= values[i, j] >= 0


@njit(cache=True)
def _valid_rows(floats: tuple, integers: tuple, ok: np.ndarray) -> None:
    """ok[i] &= row i of every float array (n, k) has a finite sum and no integer array a
    negative entry in row i."""
    for g in range(len(floats)):
        _finite_rows(floats[g], ok)
    for g in range(len(integers)):
        _nonnegative_rows(integers[g], ok)


@dataclass
class Broadcast:
    """The public variables of n robots, one row per robot (L = number of leaders).

    velocity: (n, 2) m/s, own odometry in the sender's frame.
    command: (n, 2) m/s, the motion vector the sender chose, in its frame (`smoothing`).
    boundary: (n,) bool, the robot has an open sector (McLurkin and Demaine).
    boundary_angle: (n,) rad, running average of open-sector angles along its boundary.
    large_boundary: (n,) bool, on the exterior or on a hole too large to ignore.
    leader_hops: (n, L) int32, minimum hop count to each leader.
    leader_velocity: (n, L, 2) m/s, the leader's velocity passed down the hop tree.
    leader_direction: (n, L, 2) unit vectors toward each leader, merged along the tree.
    help: (n, L) help signal of leaders with too few neighbours, decaying per hop.
    boundary_hops: (n,) int32, b(r), hops to the nearest large boundary.
    thickness: (n,) int32, t(r), hops.
    centre_hops: (n,) int32, h(r), hops to the circle centre that gave t(r).
    thickness_ema: (n,) hops, exponential moving average of t(r).
    density_raw: (n,) robots/m^2, own estimate.
    density: (n,) robots/m^2, averaged with the neighbours' own estimates.
    demand: (n,) demand for robots at a tense critical link, decaying per hop (stretch).
    """

    velocity: np.ndarray
    command: np.ndarray
    boundary: np.ndarray
    boundary_angle: np.ndarray
    large_boundary: np.ndarray
    leader_hops: np.ndarray
    leader_velocity: np.ndarray
    leader_direction: np.ndarray
    help: np.ndarray
    boundary_hops: np.ndarray
    thickness: np.ndarray
    centre_hops: np.ndarray
    thickness_ema: np.ndarray
    density_raw: np.ndarray
    density: np.ndarray
    demand: np.ndarray

    @classmethod
    def initial(cls, n: int, leaders: int, **given: np.ndarray) -> Broadcast:
        """What a robot that has heard nothing yet broadcasts (but the fields `given`)."""
        fresh = {
            "velocity": lambda: np.zeros((n, 2)),
            "command": lambda: np.zeros((n, 2)),
            "boundary": lambda: np.zeros(n, bool),
            "boundary_angle": lambda: np.full(n, np.pi),
            "large_boundary": lambda: np.zeros(n, bool),
            "leader_hops": lambda: np.full((n, leaders), HOPS_UNKNOWN, np.int32),
            "leader_velocity": lambda: np.zeros((n, leaders, 2)),
            "leader_direction": lambda: np.zeros((n, leaders, 2)),
            "help": lambda: np.zeros((n, leaders)),
            "boundary_hops": lambda: np.full(n, HOPS_UNKNOWN, np.int32),
            "thickness": lambda: np.zeros(n, np.int32),
            "centre_hops": lambda: np.zeros(n, np.int32),
            "thickness_ema": lambda: np.zeros(n),
            "density_raw": lambda: np.zeros(n),
            "density": lambda: np.zeros(n),
            "demand": lambda: np.zeros(n),
        }
        return cls(**given, **{name: make() for name, make in fresh.items() if name not in given})

    @property
    def leaders(self) -> int:
        return self.leader_hops.shape[1]

    def __len__(self) -> int:
        return self.velocity.shape[0]

    def take(self, rows: np.ndarray) -> Broadcast:
        """The broadcasts of the given rows (an index array or a boolean mask)."""
        rows = _indices(rows)
        return Broadcast(**{name: getattr(self, name).take(rows, axis=0) for name in _FIELDS})

    def put(self, rows: np.ndarray, other: Broadcast) -> None:
        """Overwrite the given rows (an index array or a boolean mask) with `other`'s rows, in
        order."""
        rows = _indices(rows)
        if _is_range(rows, len(self)):
            rows = slice(rows[0], rows[-1] + 1)
        for name in _FIELDS:
            getattr(self, name)[rows] = getattr(other, name)

    def valid_rows(self) -> np.ndarray:
        """(n,) bool: rows whose numbers are finite and in range; others must be ignored.

        A float row is valid iff its sum is finite, an integer row iff no entry is negative.
        """
        ok = np.ones(len(self), bool)
        _valid_rows(self._rows(np.float64), self._rows(np.int32), ok)
        return ok

    def _rows(self, dtype: type) -> tuple[np.ndarray, ...]:
        """The fields of `dtype` as writeable C-contiguous (n, k) arrays of it (copies where a
        field is not), so that one compiled kernel reads any producer's broadcasts."""
        n = len(self)
        rows = []
        for name in _OF_DTYPE[dtype]:
            value = np.ascontiguousarray(getattr(self, name), dtype)
            if not value.flags.writeable:
                value = value.copy()
            rows.append(value.reshape(n, math.prod(value.shape[1:])))
        return tuple(rows)

    def copy(self) -> Broadcast:
        return Broadcast(**{name: getattr(self, name).copy() for name in _FIELDS})

    def table_rows(self) -> tuple[Broadcast, np.ndarray]:
        """(table, rows): row e of these broadcasts is row rows[e] of table (here itself).
        Kernels read heard fields as table.field[rows[e]] without a per-link copy."""
        return self, np.arange(len(self))


class Heard(Broadcast):
    """The broadcasts heard on E links: row `rows[e]` of the broadcasts `table` on link e.

    A Broadcast of E rows whose fields are gathered from the table when first read, so the
    fields no rule reads, and those read only at a few links (`at`), are never copied per link.
    The table must not change while the view is in use.
    """

    def __init__(self, table: Broadcast, rows: np.ndarray) -> None:
        self.table = table
        self.rows = rows

    def __getattr__(self, name: str) -> np.ndarray:
        if name not in _FIELDS:
            raise AttributeError(name)
        value = getattr(self.table, name).take(self.rows, axis=0)
        setattr(self, name, value)
        return value

    @property
    def leaders(self) -> int:
        return self.table.leaders

    def __len__(self) -> int:
        return self.rows.shape[0]

    def take(self, rows: np.ndarray) -> Heard:
        return Heard(self.table, self.rows[rows])

    def put(self, rows: np.ndarray, other: Broadcast) -> None:
        raise TypeError("heard broadcasts are read-only")

    def valid_rows(self) -> np.ndarray:
        return self.table.valid_rows()[self.rows]

    def table_rows(self) -> tuple[Broadcast, np.ndarray]:
        return self.table, np.ascontiguousarray(self.rows, np.int64)


_FIELDS = frozenset(f.name for f in fields(Broadcast))
_OF_DTYPE = {
    dtype: tuple(name for name, v in vars(Broadcast.initial(0, 0)).items() if v.dtype == dtype)
    for dtype in (np.float64, np.int32)
}
"""The float and the integer fields (what `valid_rows` checks; the rest are flags)."""


def _indices(rows: np.ndarray) -> np.ndarray:
    """Row indices from an index array or a boolean mask."""
    rows = np.asarray(rows)
    if rows.dtype == bool:
        return np.flatnonzero(rows)
    return rows if rows.size else rows.astype(np.int64)


def _is_range(rows: np.ndarray, size: int) -> bool:
    """`rows` are first, first + 1, ..., last, all below `size` (a slice then assigns the same
    numbers as the index array, several times faster)."""
    if rows.size == 0 or rows[0] < 0 or rows[-1] >= size or rows[-1] - rows[0] != rows.size - 1:
        return False
    return bool((np.diff(rows) == 1).all())


@dataclass
class LocalView:
    """The local views of B robots for one tick.

    velocity: (B, 2) m/s, own velocity from odometry, body frame.
    omega: (B,) rad/s, own turn rate from odometry.
    leader: (B,) int, index of the leader this robot is, -1 for ordinary robots.
    leader_command: (B, 2) m/s, body frame, the external motion of a leader (zero otherwise).
    own: Broadcast (B rows), what each robot broadcast last tick (its own memory).
    edge_robot: (E,) int, which robot of the batch hears link e; ascending.
    neighbour_id: (E,) int, the neighbour's unique id.
    rel_pos: (E, 2) m, the neighbour's position in the receiver's body frame.
    rel_heading: (E,) rad, neighbour heading minus receiver heading.
    heard: Broadcast (E rows), the neighbour's broadcast from the previous tick.
    tick: the robot's own tick counter (60 per simulated second).
    """

    velocity: np.ndarray
    omega: np.ndarray
    leader: np.ndarray
    leader_command: np.ndarray
    own: Broadcast
    edge_robot: np.ndarray
    neighbour_id: np.ndarray
    rel_pos: np.ndarray
    rel_heading: np.ndarray
    heard: Broadcast
    tick: int = 0

    @property
    def robots(self) -> int:
        return self.velocity.shape[0]

    @property
    def links(self) -> int:
        return self.edge_robot.shape[0]

    def compiled_layout(self) -> LocalView:
        """The same view with int64 indices and float64 numbers, C-contiguous: the one layout
        the kernels are compiled (and cached) for, whichever producer made the view. Arrays
        already in it are kept, not copied."""
        changed = {
            name: np.ascontiguousarray(value, dtype)
            for name, dtype in _LAYOUT.items()
            if not _in_layout(value := getattr(self, name), dtype)
        }
        return replace(self, **changed) if changed else self

    def only_links(self, keep: np.ndarray) -> LocalView:
        """The same view with only the links where `keep` (E,) is true."""
        return replace(
            self,
            edge_robot=self.edge_robot[keep],
            neighbour_id=self.neighbour_id[keep],
            rel_pos=np.compress(keep, self.rel_pos, axis=0),
            rel_heading=self.rel_heading[keep],
            heard=self.heard.take(keep),
        )


_LAYOUT = {
    **dict.fromkeys(("leader", "edge_robot", "neighbour_id"), np.int64),
    **dict.fromkeys(("velocity", "omega", "leader_command", "rel_pos", "rel_heading"), np.float64),
}
"""The dtype of each array of a LocalView in its compiled layout."""


def _in_layout(value: object, dtype: type) -> bool:
    return isinstance(value, np.ndarray) and value.dtype == dtype and value.flags.c_contiguous
