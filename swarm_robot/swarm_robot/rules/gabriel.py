"""The reduced neighbourhood N'_r by the Gabriel condition (paper, Section III-C).

The link from r to n is kept iff no other neighbour w of r lies strictly inside the circle
with diameter r n, i.e. for no w:  |q_w - q_n / 2| < |q_n| / 2  (r at the origin of its frame),
equivalently |q_w|^2 < q_w . q_n. A robot that could block r n is within range of r, so the
test needs only r's own view. (w = n gives equality, so it never blocks itself.)

Each link is tested against all of its robot's links in one branch-free loop.
"""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel


def gabriel_links(view: LocalView, nb: Neighbourhood) -> np.ndarray:
    """(E,) bool, the links that satisfy the Gabriel condition."""
    return gabriel_kernel(nb.start, nb.count, nb.x, nb.y)


@kernel
def gabriel_kernel(
    start: np.ndarray, count: np.ndarray, x: np.ndarray, y: np.ndarray
) -> np.ndarray:
    """(E,) bool: no other link of the same robot blocks the link (|q_w|^2 < q_w . q_n; for
    w = n both sides are the same sum, so a link never blocks itself)."""
    kept = np.empty(x.shape[0], np.bool_)
    square = x * x + y * y
    for r in range(start.shape[0]):
        first, last = start[r], start[r] + count[r]
        for n in range(first, last):
            blocked = 0
            for w in range(first, last):  # no branch: the compiler vectorises it
                blocked += square[w] < x[n] * x[w] + y[n] * y[w]
            kept[n] = blocked == 0
    return kept
