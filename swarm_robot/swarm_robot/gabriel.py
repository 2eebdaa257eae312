"""The reduced neighbourhood N'_r by the Gabriel condition (paper, Section III-C).

The link from r to n is kept iff no other neighbour w of r lies strictly inside the circle
with diameter r n, i.e. for no w:  |q_w - q_n / 2| < |q_n| / 2  (r at the origin of its frame),
equivalently |q_w|^2 < q_w . q_n. A robot that could block r n is within range of r, so the
test needs only r's own view. (w = n gives equality, so it never blocks itself.)
"""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.neighbourhood import Neighbourhood


def gabriel_links(view: LocalView, nb: Neighbourhood) -> np.ndarray:
    """(E,) bool, the links that satisfy the Gabriel condition."""
    q = nb.padded(view.rel_pos, 1e6)
    dot = np.matmul(q, q.transpose(0, 2, 1))
    square = np.diagonal(dot, axis1=1, axis2=2)
    blocked = (square[:, :, None] < dot).any(axis=1)
    return ~blocked[view.edge_robot, nb.slot]
