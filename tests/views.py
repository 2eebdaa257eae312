"""Local views of constructed configurations, for tests: brute-force range, no line of sight."""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import Broadcast, LocalView


def hexagonal_patch(rings: int, spacing: float) -> np.ndarray:
    """(n, 2) m, a hexagon of `rings` rings around a centre robot, triangular lattice."""
    points = [(0.0, 0.0)]
    corners = [np.array([np.cos(a), np.sin(a)]) for a in np.arange(6) * np.pi / 3]
    for ring in range(1, rings + 1):
        for k in range(6):
            start, end = corners[k] * ring, corners[(k + 1) % 6] * ring
            for s in range(ring):
                points.append(tuple(start + (end - start) * s / ring))
    return np.array(points) * spacing


def lattice_strip(width_rows: int, length: int, spacing: float) -> np.ndarray:
    """(n, 2) m, a strip of a triangular lattice: `width_rows` rows of `length` robots."""
    rows = []
    for r in range(width_rows):
        x = np.arange(length) * spacing + (r % 2) * spacing / 2
        rows.append(np.column_stack((x, np.full(length, r * spacing * np.sqrt(3) / 2))))
    return np.concatenate(rows)


def build_view(
    positions: np.ndarray,
    headings: np.ndarray | None = None,
    radio_range: float = 1.2,
    broadcasts: Broadcast | None = None,
    leaders: int = 1,
    leader_ids: dict[int, int] | None = None,
    velocities: np.ndarray | None = None,
    tick: int = 1000,
) -> LocalView:
    """The local views of all robots at `positions` (world frame), with their broadcasts."""
    n = len(positions)
    headings = np.zeros(n) if headings is None else headings
    broadcasts = Broadcast.initial(n, leaders) if broadcasts is None else broadcasts
    velocities = np.zeros((n, 2)) if velocities is None else velocities
    delta = positions[None, :, :] - positions[:, None, :]
    dist = np.linalg.norm(delta, axis=2)
    receiver, sender = np.nonzero((dist < radio_range) & ~np.eye(n, dtype=bool))
    c, s = np.cos(headings[receiver]), np.sin(headings[receiver])
    d = delta[receiver, sender]
    rel = np.column_stack((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    rel_heading = np.angle(np.exp(1j * (headings[sender] - headings[receiver])))
    cv, sv = np.cos(headings), np.sin(headings)
    body_velocity = np.column_stack(
        (
            cv * velocities[:, 0] + sv * velocities[:, 1],
            -sv * velocities[:, 0] + cv * velocities[:, 1],
        )
    )
    leader = np.full(n, -1)
    for robot, index in (leader_ids or {}).items():
        leader[robot] = index
    return LocalView(
        velocity=body_velocity,
        omega=np.zeros(n),
        leader=leader,
        leader_command=np.zeros((n, 2)),
        own=broadcasts,
        edge_robot=receiver,
        neighbour_id=sender,
        rel_pos=rel,
        rel_heading=rel_heading,
        heard=broadcasts.take(sender),
        tick=tick,
    )
