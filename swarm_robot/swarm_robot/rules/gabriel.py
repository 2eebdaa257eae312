"""The reduced neighbourhood N'_r by the Gabriel condition (paper, Section III-C).

The link from r to n is kept iff no other neighbour w of r lies strictly inside the circle
with diameter r n, i.e. for no w:  |q_w - q_n / 2| < |q_n| / 2  (r at the origin of its frame),
equivalently |q_w|^2 < q_w . q_n. A robot that could block r n is within range of r, so the
test needs only r's own view. (w = n gives equality, so it never blocks itself.)

Four links of a robot at a time are tested against all of its links in one branch-free loop
(four independent tests per neighbour w: the processor runs them side by side).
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
        for n0 in range(first, last, 4):  # links n0..n3; past the last, the last link again
            n1, n2, n3 = min(n0 + 1, last - 1), min(n0 + 2, last - 1), min(n0 + 3, last - 1)
            x0, x1, x2, x3 = x[n0], x[n1], x[n2], x[n3]
            y0, y1, y2, y3 = y[n0], y[n1], y[n2], y[n3]
            b0 = b1 = b2 = b3 = False
            for w in range(first, last):
                sw, xw, yw = square[w], x[w], y[w]
                b0 |= sw < x0 * xw + y0 * yw
                b1 |= sw < x1 * xw + y1 * yw
                b2 |= sw < x2 * xw + y2 * yw
                b3 |= sw < x3 * xw + y3 * yw
            kept[n0], kept[n1], kept[n2], kept[n3] = not b0, not b1, not b2, not b3
    return kept
