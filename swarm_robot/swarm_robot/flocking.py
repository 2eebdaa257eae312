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

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.neighbourhood import Neighbourhood, turned
from swarm_robot.params import ControllerParams


def sigma_norm(z: np.ndarray, eps: float) -> np.ndarray:
    """||z||_s for distances z (...) in m."""
    return (np.sqrt(1.0 + eps * z * z) - 1.0) / eps


def bump(z: np.ndarray, h: float) -> np.ndarray:
    """rho_h(z)."""
    inside = 0.5 * (1.0 + np.cos(np.pi * (z - h) / (1.0 - h)))
    return np.where(z < h, 1.0, np.where(z <= 1.0, inside, 0.0))


def action(z: np.ndarray, a: float, b: float) -> np.ndarray:
    """phi(z): attraction for z > 0, repulsion for z < 0, phi(0) = 0."""
    c = abs(a - b) / np.sqrt(4.0 * a * b)
    shifted = z + c
    return 0.5 * ((a + b) * shifted / np.sqrt(1.0 + shifted * shifted) + (a - b))


def lattice_force(
    nb: Neighbourhood, p: ControllerParams, z: np.ndarray, adjacency: np.ndarray
) -> np.ndarray:
    """(B, 2) sum_j phi_a(||q_ij||_s) n_ij: attraction beyond d, repulsion below it.

    z: (E,) ||q_ij||_s, adjacency: (E,) rho_h(z / r_a), as `flocking_force` computes them."""
    unit = p.flock_unit
    d_a = sigma_norm(np.asarray(p.flock_distance / unit), p.flock_eps)
    magnitude = adjacency * action(z - d_a, p.flock_a, p.flock_b)
    scale = np.sqrt(1.0 + p.flock_eps * (nb.distance / unit) ** 2)
    return np.column_stack(
        (nb.sum(magnitude * (nb.x / unit / scale)), nb.sum(magnitude * (nb.y / unit / scale)))
    )


def consensus_force(view: LocalView, nb: Neighbourhood, adjacency: np.ndarray) -> np.ndarray:
    """(B, 2) mean_j a_ij (p_j - p_i), velocities in the receiver's frame (m/s)."""
    heard = view.heard.velocity
    theirs_x, theirs_y = turned(heard[:, 0], heard[:, 1], nb.turn_cos, nb.turn_sin)
    mine = nb.spread(view.velocity)
    count = np.maximum(nb.count, 1)
    return np.column_stack(
        (
            nb.sum(adjacency * (theirs_x - mine[:, 0])) / count,
            nb.sum(adjacency * (theirs_y - mine[:, 1])) / count,
        )
    )


def flocking_force(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> np.ndarray:
    """(B, 2) the weighted Olfati-Saber control u_i."""
    r_a = sigma_norm(np.asarray(p.radio_range / p.flock_unit), p.flock_eps)
    z = sigma_norm(nb.distance / p.flock_unit, p.flock_eps)
    adjacency = bump(z / r_a, p.flock_h)
    return p.weight_flocking * lattice_force(nb, p, z, adjacency) + (
        p.weight_consensus * consensus_force(view, nb, adjacency)
    )
