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

import math

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules.boundary import BoundaryState
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel, segment_sum, unit_component


def raw_density(nb: Neighbourhood, state: BoundaryState, p: ControllerParams) -> np.ndarray:
    """(B,) robots/m^2, own estimate."""
    return raw_density_kernel(
        nb.start,
        nb.count,
        nb.distance,
        state.boundary,
        state.gap,
        state.closed_gap_mean,
        p.radio_range,
        p.close_range,
        p.close_weight,
    )


@kernel
def raw_density_kernel(
    start: np.ndarray,
    count: np.ndarray,
    distance: np.ndarray,
    boundary: np.ndarray,
    gap: np.ndarray,
    closed_gap_mean: np.ndarray,
    radio_range: float,
    close_range: float,
    close_weight: float,
) -> np.ndarray:
    """(B,) robots/m^2, the weighted neighbour count over the observable area A_r (m^2): the
    disc of radio range with the widest exterior sector set to an average closed one."""
    weight = np.empty(distance.shape[0])
    for e in range(distance.shape[0]):
        weight[e] = close_weight if distance[e] < close_range else 1.0
    raw = np.empty(start.shape[0])
    for r in range(start.shape[0]):
        first, n = start[r], count[r]
        opening, filler = 0.0, 0.0
        if boundary[r]:
            opening = min(gap[r], 2 * np.pi)
            filler = 0.0 if math.isnan(closed_gap_mean[r]) else closed_gap_mean[r]
        area = 0.5 * radio_range**2 * max(2 * np.pi - opening + filler, 1e-6)
        raw[r] = segment_sum(weight, first, n) / area
    return raw


def averaged_density(view: LocalView, nb: Neighbourhood, raw: np.ndarray) -> np.ndarray:
    """(B,) robots/m^2, own estimate averaged with the neighbours' own estimates."""
    table, rows = view.heard.table_rows()
    return averaged_kernel(nb.start, nb.count, table.density_raw, rows, raw)


@kernel
def averaged_kernel(
    start: np.ndarray, count: np.ndarray, heard_raw: np.ndarray, rows: np.ndarray, raw: np.ndarray
) -> np.ndarray:
    """(B,) (rho_raw(r) + sum_n rho_raw(n)) / (1 + |N_r|)."""
    heard = heard_raw[rows]
    averaged = np.empty(start.shape[0])
    for r in range(start.shape[0]):
        first, n = start[r], count[r]
        averaged[r] = (raw[r] + segment_sum(heard, first, n)) / (1.0 + n)
    return averaged


def density_force(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> np.ndarray:
    """(B, 2): toward neighbours sparser than rho*, away from denser ones (m * (1/m^2)^2)."""
    table, rows = view.heard.table_rows()
    return density_kernel(
        nb.start,
        nb.count,
        nb.x,
        nb.y,
        nb.distance,
        table.density,
        rows,
        p.density_target,
        p.radio_range,
    )


@kernel
def density_kernel(
    start: np.ndarray,
    count: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    distance: np.ndarray,
    heard_density: np.ndarray,
    rows: np.ndarray,
    target: float,
    radio_range: float,
) -> np.ndarray:
    """(B, 2) -sum_n pbar_r(n) phi(rho(n) - rho*), the neighbours' averaged densities heard."""
    push_x, push_y = np.empty(x.shape[0]), np.empty(x.shape[0])
    heard = heard_density[rows]
    for e in range(x.shape[0]):  # selects, no branch, no gather: the compiler vectorises it
        diff = heard[e] - target
        length = distance[e] if diff <= 0 else radio_range - distance[e]
        magnitude = -diff * abs(diff) * length
        push_x[e] = magnitude * unit_component(x[e], distance[e])
        push_y[e] = magnitude * unit_component(y[e], distance[e])
    force = np.empty((start.shape[0], 2))
    for r in range(start.shape[0]):
        first, n = start[r], count[r]
        force[r, 0] = segment_sum(push_x, first, n)
        force[r, 1] = segment_sum(push_y, first, n)
    return force
