"""The receivers' neighbour tables: a lost message is a missed update, not a lost neighbour.

An r-one (like the paper's simulator) keeps a table of the neighbours it has heard and drops
an entry only after ``timeout`` ticks without news. For a directed link r <- s that is in
range and line of sight at tick k, with last(r, s) the last tick at which r received s:

    age(k) = 0 if the message of tick k arrives, else k - last(r, s),
    the link is delivered  iff  age(k) <= timeout,

and a delivered link whose message was lost carries what r received at tick last(r, s): the
relative pose of that tick here, the broadcast of that tick in the medium
(``medium.assemble_views``). Only lost messages are bridged: a link that leaves range or line
of sight, or whose sender fails, leaves the table at once, so without message loss the table
changes nothing (the paper's simulator also kept such neighbours for 3 steps).
"""

import numpy as np
from numpy.typing import NDArray

BoolArray = NDArray[np.bool_]
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

NEVER = np.iinfo(np.int64).min // 2
"""Tick of the last message of a link never heard (older than any timeout)."""


class NeighbourTable:
    """Per directed link (a key, e.g. receiver id x robots + sender id): the last tick a
    message arrived and the relative pose it gave."""

    def __init__(self, timeout: int) -> None:
        """``timeout``: ticks without news after which a link is no longer delivered."""
        self.timeout = timeout
        self.key = np.zeros(0, np.int64)  # ascending
        self.heard = np.zeros(0, np.int64)  # tick of the last message
        self.rel_pos = np.zeros((0, 2))
        self.rel_heading = np.zeros(0)

    def last_heard(self, key: IntArray) -> tuple[IntArray, IntArray]:
        """(E,) tick of the last message of each link ``key`` (``NEVER`` if not in the table),
        and (E,) its row in the table (meaningful only where it is in the table)."""
        row = np.minimum(np.searchsorted(self.key, key), max(len(self.key) - 1, 0))
        found = self.key[row] == key if len(self.key) else np.zeros(len(key), bool)
        last = np.full(len(key), NEVER)
        last[found] = self.heard[row[found]]
        return last, row

    def deliver(
        self,
        key: IntArray,
        received: BoolArray,
        rel_pos: FloatArray,
        rel_heading: FloatArray,
        tick: int,
    ) -> tuple[BoolArray, IntArray, FloatArray, FloatArray]:
        """The links of tick ``tick`` as the receivers know them; the table is updated.

        ``key`` (E,) are the links in range and line of sight, ascending; ``received`` (E,)
        says whose message arrived this tick; ``rel_pos`` (R, 2) m and ``rel_heading`` (R,) rad
        are the measurements of the R received links. Returns ``(delivered (E,), age (D,),
        rel_pos (D, 2), rel_heading (D,))`` for the D delivered links, in ``key`` order.
        """
        last, row = self.last_heard(key)
        age = np.where(received, 0, tick - last)
        delivered = age <= self.timeout
        pos, heading = np.zeros((len(key), 2)), np.zeros(len(key))
        pos[received], heading[received] = rel_pos, rel_heading
        stale = delivered & ~received
        pos[stale], heading[stale] = self.rel_pos[row[stale]], self.rel_heading[row[stale]]
        self.key, self.heard = key[delivered], tick - age[delivered]
        self.rel_pos, self.rel_heading = pos[delivered], heading[delivered]
        return delivered, age[delivered], self.rel_pos.copy(), self.rel_heading.copy()
