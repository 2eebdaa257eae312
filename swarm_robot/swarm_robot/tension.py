"""Boundary tension after Lee and McLurkin (2014).

A boundary robot r with boundary neighbours u and v is pushed toward their midpoint,

    f_r = (q_u + q_v) / 2 - q_r   (= (q_u + q_v) / 2 in r's own frame, m),

which straightens and shortens the boundary.
"""

from __future__ import annotations

import numpy as np

from swarm_robot.boundary import BoundaryState
from swarm_robot.local_view import LocalView, at


def tension_force(view: LocalView, state: BoundaryState) -> np.ndarray:
    """(B, 2) m, toward the midpoint of the two boundary neighbours (zero off the boundary)."""
    has_pair = (state.left >= 0) & (state.right >= 0) & (state.left != state.right)
    left, right = at(view.rel_pos, state.left), at(view.rel_pos, state.right)
    return np.where(has_pair[:, None], 0.5 * (left + right), 0.0)
