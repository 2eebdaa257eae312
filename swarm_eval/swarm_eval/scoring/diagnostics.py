"""Where and how a swarm broke: diagnostics of the tick of disconnection.

Measured on the true communication graph (range and line of sight) of the live robots:
- the detached part: the robots outside the largest component, and how many leaders they hold;
- the gap: the shortest distance between a detached robot and the largest component, the
  distance of the gap's midpoint from the nearest leader, and the robots within radio range of
  that midpoint;
- thinness: the share of robots with at most two neighbours (single-file chains);
- the swarm's own tree: on the last connected tick, the length of the tree that the
  communication graph spans between the leaders (the Kou-Markowsky-Berman 2-approximation of
  the Steiner tree in the graph: shortest paths between leaders, weighted by link length, merged
  along a minimum spanning tree of their lengths), to hold against the leaders' Euclidean
  Steiner length: the excess is robots spent on detours and misplaced junctions.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra, minimum_spanning_tree


@dataclass(frozen=True)
class Breakage:
    """detached_robots, detached_leaders: outside the largest component; gap_m: m, the gap's
    width; gap_leader_m: m, from its midpoint to the nearest leader; gap_robots: robots within
    range of the midpoint; thin_share: robots with <= 2 neighbours / robots; tree_length: m,
    the swarm's tree between the leaders on the last connected tick (nan if unknown)."""

    detached_robots: int
    detached_leaders: int
    gap_m: float
    gap_leader_m: float
    gap_robots: int
    thin_share: float
    tree_length: float


def graph_tree_length(
    positions: np.ndarray, receiver: np.ndarray, sender: np.ndarray, leader_rows: np.ndarray
) -> float:
    """m, the KMB tree between the leader rows in the graph of links weighted by length."""
    n = positions.shape[0]
    weight = np.linalg.norm(positions[receiver] - positions[sender], axis=1)
    graph = coo_matrix((np.maximum(weight, 1e-12), (receiver, sender)), shape=(n, n)).tocsr()
    dist, pred = dijkstra(graph, directed=False, indices=leader_rows, return_predecessors=True)
    between = dist[:, leader_rows]
    if not np.isfinite(between).all():
        return float("nan")
    spanning = minimum_spanning_tree(np.maximum(between, 1e-12)).tocoo()
    used: set[tuple[int, int]] = set()
    for a, b in zip(spanning.row, spanning.col, strict=True):
        node = int(leader_rows[b])
        while node != leader_rows[a]:
            back = int(pred[a, node])
            used.add((min(node, back), max(node, back)))
            node = back
    return float(sum(np.linalg.norm(positions[i] - positions[j]) for i, j in used))


def breakage(
    positions: np.ndarray,
    labels: np.ndarray,
    leader_rows: np.ndarray,
    receiver: np.ndarray,
    radio_range: float,
    tree_length: float,
) -> Breakage:
    """Diagnostics of a disconnected tick: positions (m, 2) m, component labels (m,),
    leader_rows (L,) rows of the leaders, receiver (E,) link receivers (both directions)."""
    main = np.bincount(labels).argmax()
    detached = labels != main
    inside, outside = positions[~detached], positions[detached]
    gaps = np.linalg.norm(outside[:, None, :] - inside[None, :, :], axis=2)
    i, j = np.unravel_index(np.argmin(gaps), gaps.shape)
    middle = 0.5 * (outside[i] + inside[j])
    near = np.linalg.norm(positions - middle, axis=1) < radio_range
    degree = np.bincount(receiver, minlength=positions.shape[0])
    return Breakage(
        detached_robots=int(detached.sum()),
        detached_leaders=int(detached[leader_rows].sum()),
        gap_m=float(gaps[i, j]),
        gap_leader_m=float(np.linalg.norm(positions[leader_rows] - middle, axis=1).min()),
        gap_robots=int(near.sum()),
        thin_share=float((degree <= 2).mean()),
        tree_length=tree_length,
    )
