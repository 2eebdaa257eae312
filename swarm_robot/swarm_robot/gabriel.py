"""The reduced neighbourhood N'_r by the Gabriel condition (paper, Section III-C).

The link from r to n is kept iff no other neighbour w of r lies strictly inside the circle
with diameter r n, i.e. for no w:  |q_w - q_n / 2| < |q_n| / 2  (r at the origin of its frame),
equivalently |q_w|^2 < q_w . q_n. A robot that could block r n is within range of r, so the
test needs only r's own view. (w = n gives equality, so it never blocks itself.)

The test is evaluated elementwise once per unordered pair {n, w} of one robot's links: the
dot product q_w . q_n serves both directions, w blocking n and n blocking w. The pairs are
tested in blocks of whole robots with about _BLOCK_PAIRS pairs each, so that a block's arrays
stay in the processor cache (at 1600 robots this halves the time).
"""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.neighbourhood import Neighbourhood

_BLOCK_PAIRS = 16384
"""Link pairs tested at a time."""


def gabriel_links(view: LocalView, nb: Neighbourhood) -> np.ndarray:
    """(E,) bool, the links that satisfy the Gabriel condition."""
    slot = np.arange(view.links) - nb.spread(nb.start)
    blocked = np.empty(view.links, bool)
    bounds = block_bounds(nb, slot)
    for low, high in zip(bounds[:-1], bounds[1:], strict=True):
        part = slice(low, high)
        blocked[part] = blocked_links(nb.x[part], nb.y[part], slot[part])
    return ~blocked


def block_bounds(nb: Neighbourhood, slot: np.ndarray) -> np.ndarray:
    """Link indices that cut the links into blocks of whole robots of about _BLOCK_PAIRS pairs
    (a robot with more pairs gets a block of its own); first 0, last E."""
    links = slot.size
    pairs_before = np.cumsum(slot) - slot
    total = int(pairs_before[-1] + slot[-1]) if links else 0
    first = nb.start[nb.count > 0]
    targets = np.arange(_BLOCK_PAIRS, total, _BLOCK_PAIRS)
    cut = first[np.searchsorted(pairs_before[first], targets, side="right") - 1]
    return np.unique(np.concatenate(([0], cut, [links])))


def blocked_links(x: np.ndarray, y: np.ndarray, slot: np.ndarray) -> np.ndarray:
    """(k,) bool: which of k links (whole robots; rel_pos components x, y; `slot` the position
    of each link among its robot's links) another link of the same robot blocks."""
    count = slot  # each link pairs with its robot's links before it
    first = np.cumsum(count) - count
    earlier = np.arange(int(first[-1] + count[-1]) if count.size else 0)
    earlier += np.repeat(np.arange(count.size) - slot - first, count)
    square = x * x + y * y
    dot = np.repeat(x, count)
    dot *= x[earlier]
    other = np.repeat(y, count)
    other *= y[earlier]
    dot += other
    blocked = np.zeros(count.size, bool)
    blocked[earlier[np.repeat(square, count) < dot]] = True
    paired = count > 0
    blocked[paired] |= np.logical_or.reduceat(square[earlier] < dot, first[paired])
    return blocked
