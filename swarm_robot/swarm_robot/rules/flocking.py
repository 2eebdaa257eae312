"""Olfati-Saber flocking (IEEE TAC 2006, Algorithm 1 without the gamma agent).

    ||z||_s   = (sqrt(1 + eps ||z||^2) - 1) / eps          sigma-norm
    n_ij      = (q_j - q_i) / sqrt(1 + eps ||q_j - q_i||^2)  its gradient
    rho_h(z)  = 1 on [0, h), (1 + cos(pi (z - h) / (1 - h))) / 2 on [h, 1], 0 beyond
    phi(z)    = ((a + b) sigma_1(z + c) + (a - b)) / 2,  sigma_1(z) = z / sqrt(1 + z^2),
                c = |a - b| / sqrt(4 a b)
    phi_a(z)  = rho_h(z / r_a) phi(z - d_a),  r_a = ||r||_s, d_a = ||d||_s
    u_i       = sum_j phi_a(||q_j - q_i||_s) n_ij  +  mean_j a_ij (p_j - p_i)

As in the paper's simulator the velocity consensus is averaged over the neighbours rather than
summed; the neighbour's velocity p_j arrives in its own frame and is rotated into ours.
Distances enter in units of `flock_unit` (m). In metres the sigma-norm of sub-metre distances
is nearly z^2 / 2, repulsion below d is then too weak against the many attracting neighbours
between d and r, and the lattice collapses to a fraction of d; in decimetres the sigma-norm is
nearly linear over the range and the lattice keeps its spacing d.
"""

from __future__ import annotations

import math

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel, segment_sum


@kernel
def sigma_root(z: float, eps: float) -> float:
    """sqrt(1 + eps z^2): ||z||_s = (sigma_root - 1) / eps, n_ij = q_ij / sigma_root."""
    return math.sqrt(1.0 + eps * z * z)


@kernel
def sigma_norm(z: float, eps: float) -> float:
    """||z||_s for a distance z in m."""
    return (sigma_root(z, eps) - 1.0) / eps


@kernel
def bump_angle(z: float, h: float) -> float:
    """The cosine's argument in rho_h(z) on [h, 1]: pi (z - h) / (1 - h)."""
    return np.pi * (z - h) / (1.0 - h)


@kernel
def bump(z: float, h: float, angle: float) -> float:
    """rho_h(z), given angle = bump_angle(z, h)."""
    if z < h:
        return 1.0
    if z <= 1.0:
        return 0.5 * (1.0 + math.cos(angle))
    return 0.0


@kernel
def action(z: float, a: float, b: float) -> float:
    """phi(z): attraction for z > 0, repulsion for z < 0, phi(0) = 0."""
    shifted = z + abs(a - b) / math.sqrt(4.0 * a * b)
    return 0.5 * ((a + b) * shifted / math.sqrt(1.0 + shifted * shifted) + (a - b))


def flocking_force(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> np.ndarray:
    """(B, 2) the weighted Olfati-Saber control u_i."""
    table, rows = view.heard.table_rows()
    return flocking_kernel(
        nb.start,
        nb.count,
        nb.x,
        nb.y,
        nb.distance,
        nb.turn_cos,
        nb.turn_sin,
        table.velocity,
        rows,
        view.velocity,
        p.flock_unit,
        p.flock_eps,
        p.radio_range,
        p.flock_distance,
        p.flock_h,
        p.flock_a,
        p.flock_b,
        p.weight_flocking,
        p.weight_consensus,
    )


@kernel
def flocking_kernel(
    start: np.ndarray,
    count: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    distance: np.ndarray,
    turn_cos: np.ndarray,
    turn_sin: np.ndarray,
    heard_velocity: np.ndarray,
    rows: np.ndarray,
    velocity: np.ndarray,
    unit: float,
    eps: float,
    radio_range: float,
    lattice_distance: float,
    h: float,
    a: float,
    b: float,
    weight_lattice: float,
    weight_consensus: float,
) -> np.ndarray:
    """(B, 2) weight_lattice * sum_j phi_a(||q_ij||_s) n_ij + weight_consensus *
    mean_j a_ij (p_j - p_i), lengths in units of `unit` m, velocities in m/s (p_j turned
    into the receiver's frame)."""
    r_a = sigma_norm(radio_range / unit, eps)
    d_a = sigma_norm(lattice_distance / unit, eps)
    links = x.shape[0]
    reach, angle, pull = np.empty(links), np.empty(links), np.empty(links)
    lattice_x, lattice_y = np.empty(links), np.empty(links)
    for e in range(links):  # no branch and no call: the compiler vectorises it
        root = sigma_root(distance[e] / unit, eps)
        z = (root - 1.0) / eps
        pull[e] = action(z - d_a, a, b)
        reach[e] = z / r_a
        angle[e] = bump_angle(reach[e], h)
        lattice_x[e], lattice_y[e] = x[e] / unit / root, y[e] / unit / root
    adjacency = reach
    for e in range(links):  # the cosines, in a loop of their own
        adjacency[e] = bump(reach[e], h, angle[e])
    for e in range(links):
        magnitude = adjacency[e] * pull[e]
        lattice_x[e] = magnitude * lattice_x[e]
        lattice_y[e] = magnitude * lattice_y[e]
    match_x, match_y = pull, angle  # their memory, free now: fewer large temporaries
    force = np.empty((start.shape[0], 2))
    for r in range(start.shape[0]):
        first, n = start[r], count[r]
        for e in range(first, first + n):
            heard_x, heard_y = heard_velocity[rows[e], 0], heard_velocity[rows[e], 1]
            theirs_x = turn_cos[e] * heard_x - turn_sin[e] * heard_y
            theirs_y = turn_sin[e] * heard_x + turn_cos[e] * heard_y
            match_x[e] = adjacency[e] * (theirs_x - velocity[r, 0])
            match_y[e] = adjacency[e] * (theirs_y - velocity[r, 1])
        neighbours = max(n, 1)
        force[r, 0] = weight_lattice * segment_sum(lattice_x, first, n) + weight_consensus * (
            segment_sum(match_x, first, n) / neighbours
        )
        force[r, 1] = weight_lattice * segment_sum(lattice_y, first, n) + weight_consensus * (
            segment_sum(match_y, first, n) / neighbours
        )
    return force
