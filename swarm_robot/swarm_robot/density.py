"""Density control (paper, Section III-C).

Own estimate: weighted neighbour count over the observable area,
    rho_raw(r) = sum_n w_n / A_r,  w_n = close_weight if |q_n| < close_range else 1,
    A_r = range^2 / 2 * (2 pi - G_r + g_r)
where G_r is r's widest open sector (the exterior area, 0 inside the swarm) and g_r the mean
of its sectors that are not open: the exterior is replaced by an average sector; further open
sectors stay in the area and lower the density. A robot off the boundary sees pi range^2.
Averaged: rho(r) = (rho_raw(r) + sum_n rho_raw(n)) / (1 + |N_r|).
Force, for robots off the boundary:
    f_r = - sum_n pbar_r(n) phi(rho(n) - rho*),  phi(x) = x^3 / |x| = x |x|,
    pbar_r(n) = unit(q_n) |q_n| if rho(n) <= rho*, else unit(q_n) (range - |q_n|).
The paper writes the sum without the minus sign, but describes "attraction to low and
repulsion from high local density neighbors"; we implement the description.
"""

from __future__ import annotations

import numpy as np

from swarm_robot.boundary import BoundaryState
from swarm_robot.local_view import LocalView
from swarm_robot.neighbourhood import Neighbourhood
from swarm_robot.params import ControllerParams


def observable_area(nb: Neighbourhood, state: BoundaryState, p: ControllerParams) -> np.ndarray:
    """(B,) m^2, the disc of radio range with the widest exterior sector set to an average one."""
    average = np.where(np.isnan(state.closed_gap_mean), 0.0, state.closed_gap_mean)
    opening = np.where(state.boundary, np.minimum(state.gap, 2 * np.pi), 0.0)
    filler = np.where(state.boundary, average, 0.0)
    return 0.5 * p.radio_range**2 * np.maximum(2 * np.pi - opening + filler, 1e-6)


def raw_density(nb: Neighbourhood, state: BoundaryState, p: ControllerParams) -> np.ndarray:
    """(B,) robots/m^2, own estimate."""
    weight = np.where(nb.distance < p.close_range, p.close_weight, 1.0)
    return nb.sum(weight) / observable_area(nb, state, p)


def averaged_density(view: LocalView, nb: Neighbourhood, raw: np.ndarray) -> np.ndarray:
    """(B,) robots/m^2, own estimate averaged with the neighbours' own estimates."""
    return (raw + nb.sum(view.heard.density_raw)) / (1.0 + nb.count)


def density_force(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> np.ndarray:
    """(B, 2): toward neighbours sparser than rho*, away from denser ones (m * (1/m^2)^2)."""
    diff = view.heard.density - p.density_target
    length = np.where(diff <= 0, nb.distance, p.radio_range - nb.distance)
    magnitude = -diff * np.abs(diff) * length
    toward_x, toward_y = nb.direction_xy
    return np.column_stack((nb.sum(magnitude * toward_x), nb.sum(magnitude * toward_y)))
