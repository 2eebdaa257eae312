"""Boundary tension after Lee and McLurkin (2014).

A boundary robot r with boundary neighbours u and v is pushed toward their midpoint,

    f_r = (q_u + q_v) / 2 - q_r   (= (q_u + q_v) / 2 in r's own frame, m),

which straightens and shortens the boundary.
"""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.rules.boundary import BoundaryState
from swarm_robot.rules.neighbourhood import kernel


def tension_force(view: LocalView, state: BoundaryState) -> np.ndarray:
    """(B, 2) m, toward the midpoint of the two boundary neighbours (zero off the boundary)."""
    return tension_kernel(view.rel_pos, state.left, state.right)


@kernel
def tension_kernel(rel_pos: np.ndarray, left: np.ndarray, right: np.ndarray) -> np.ndarray:
    """(B, 2) m, (q_left + q_right) / 2 for robots with two distinct boundary neighbours."""
    force = np.zeros((left.shape[0], 2))
    for b in range(left.shape[0]):
        u, v = left[b], right[b]
        if u >= 0 and v >= 0 and u != v:
            force[b, 0] = 0.5 * (rel_pos[u, 0] + rel_pos[v, 0])
            force[b, 1] = 0.5 * (rel_pos[u, 1] + rel_pos[v, 1])
    return force
