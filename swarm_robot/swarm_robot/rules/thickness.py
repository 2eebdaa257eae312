"""Thickness contraction (paper, Section III-C), over the Gabriel neighbourhood N'_r.

    b(r) = 0 if r is on a large boundary, else min{ b(n) + 1 | n in N'_r }
    t(r) = max( {b(r)} u { t(n) | n in N'_r, t(n) + lambda >= h(n) } )
    h(r) = 0 if t(r) = b(r), else min{ h(n) + 1 | n in N'_r, t(n) = t(r) }

A robot on a large boundary with t(r) > 1 is pulled toward its predecessor on the way to its
circle centre (the neighbour that gave it h(r)) with a strength growing linearly with an
exponential moving average of t(r): f = weight * ema(t) * unit(q_pred).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_robot.local_view import HOPS_UNKNOWN, LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules.neighbourhood import (
    ID_SPAN,
    NO_KEY,
    Neighbourhood,
    hop_key,
    kernel,
    unit_component,
)


@dataclass
class ThicknessState:
    """boundary_hops, thickness, centre_hops: (B,) int32; ema: (B,) hops; pred: (B,) link or -1."""

    boundary_hops: np.ndarray
    thickness: np.ndarray
    centre_hops: np.ndarray
    ema: np.ndarray
    pred: np.ndarray


def thickness(
    view: LocalView, nb: Neighbourhood, reduced: np.ndarray, large: np.ndarray, p: ControllerParams
) -> ThicknessState:
    """b, t, h of every robot from the neighbours' previous values over the links `reduced`."""
    table, rows = view.heard.table_rows()
    return ThicknessState(
        *thickness_kernel(
            nb.start,
            nb.count,
            view.neighbour_id,
            reduced,
            large,
            table.boundary_hops,
            table.thickness,
            table.centre_hops,
            rows,
            view.own.thickness_ema,
            p.thickness_lambda,
            p.thickness_ema,
        )
    )


@kernel
def thickness_kernel(
    start: np.ndarray,
    count: np.ndarray,
    neighbour_id: np.ndarray,
    reduced: np.ndarray,
    large: np.ndarray,
    heard_boundary_hops: np.ndarray,
    heard_thickness: np.ndarray,
    heard_centre_hops: np.ndarray,
    rows: np.ndarray,
    own_ema: np.ndarray,
    lam: int,
    ema_factor: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(b, t, h (B,) int32, ema (B,), pred (B,) link or -1): the three formulas over the links
    `reduced` (E,), pred the lowest-h neighbour of equal t (the smaller id on ties)."""
    robots = start.shape[0]
    b_out, t_out = np.empty(robots, np.int32), np.empty(robots, np.int32)
    h_out, ema, pred_out = np.empty(robots, np.int32), np.empty(robots), np.empty(robots, np.int64)
    for r in range(robots):
        first, n = start[r], count[r]
        b_min, t_max = HOPS_UNKNOWN - 1, 0
        for e in range(first, first + n):  # selects, no branch
            row = rows[e]
            b_n, t_n = int(heard_boundary_hops[row]), int(heard_thickness[row])
            h_n = int(heard_centre_hops[row])
            b_min = min(b_min, b_n) if reduced[e] & (b_n < HOPS_UNKNOWN) else b_min
            t_max = max(t_max, t_n) if reduced[e] & (t_n + lam >= h_n) else t_max
        b = 0 if large[r] else min(b_min + 1, HOPS_UNKNOWN)
        b_known = b if b < HOPS_UNKNOWN else 0
        t = max(b_known, t_max)
        pred, best = -1, NO_KEY
        for e in range(first, first + n):  # the first link of the lowest key
            if reduced[e] and int(heard_thickness[rows[e]]) == t:
                key = hop_key(int(heard_centre_hops[rows[e]]), neighbour_id[e])
                if key < best:
                    pred, best = e, key
        if t == b_known:
            h, pred = 0, -1
        elif pred >= 0:
            h = best // ID_SPAN + 1
        else:
            h = t + lam + 1
        b_out[r], t_out[r], h_out[r], pred_out[r] = b, t, h, pred
        ema[r] = ema_factor * own_ema[r] + (1 - ema_factor) * t
    return b_out, t_out, h_out, ema, pred_out


def compression_force(
    view: LocalView, nb: Neighbourhood, state: ThicknessState, large: np.ndarray
) -> np.ndarray:
    """(B, 2) hops, ema(t) * unit(q_pred) for robots of large boundaries with t > 1."""
    return compression_kernel(
        nb.x, nb.y, nb.distance, state.thickness, state.ema, state.pred, large
    )


@kernel
def compression_kernel(
    x: np.ndarray,
    y: np.ndarray,
    distance: np.ndarray,
    thickness: np.ndarray,
    ema: np.ndarray,
    pred: np.ndarray,
    large: np.ndarray,
) -> np.ndarray:
    """(B, 2) ema * unit(q_pred) where large, t > 1 and a predecessor exists; else zero."""
    force = np.zeros((pred.shape[0], 2))
    for r in range(pred.shape[0]):
        e = pred[r]
        if large[r] and thickness[r] > 1 and e >= 0:
            force[r, 0] = ema[r] * unit_component(x[e], distance[e])
            force[r, 1] = ema[r] * unit_component(y[e], distance[e])
    return force
