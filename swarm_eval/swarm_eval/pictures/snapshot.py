"""One swarm state ready to draw: what every picture of `swarm-render` is made of."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_eval.scoring.steiner import SteinerTree, steiner_tree

Steiner = tuple[np.ndarray, SteinerTree]
"""Terminals (L, 2) m and their Steiner tree (edges index [terminals; steiner points])."""


@dataclass(frozen=True)
class Snapshot:
    """The swarm at one tick, in the world frame.

    positions (n, 2) m of the live robots; leader_mask and boundary_mask (n,) bool;
    failed_positions (k, 2) m where the robots failed so far were last seen; steiner the
    leaders' Steiner tree when the frame is the evaluated one; note e.g. "disconnected at 16.4 s".
    """

    tick: int
    time: float
    positions: np.ndarray
    leader_mask: np.ndarray
    boundary_mask: np.ndarray
    failed_positions: np.ndarray
    steiner: Steiner | None = None
    note: str = ""


def leader_steiner(leader_positions: np.ndarray) -> Steiner:
    """The leaders' positions (L, 2) m and their Euclidean Steiner minimal tree."""
    terminals = np.asarray(leader_positions, float).reshape(-1, 2)
    return terminals, steiner_tree(terminals)
