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

from swarm_robot.local_view import HOPS_UNKNOWN, LocalView, at
from swarm_robot.neighbourhood import Neighbourhood
from swarm_robot.params import ControllerParams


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
    heard = view.heard
    b_n = heard.boundary_hops.astype(np.int64)
    b_min = nb.min(
        np.where(reduced & (b_n < HOPS_UNKNOWN), b_n, HOPS_UNKNOWN - 1), HOPS_UNKNOWN - 1
    )
    b = np.where(large, 0, np.minimum(b_min + 1, HOPS_UNKNOWN))
    b_known = np.where(b < HOPS_UNKNOWN, b, 0)

    t_n = heard.thickness.astype(np.int64)
    h_n = heard.centre_hops.astype(np.int64)
    eligible = reduced & (t_n + p.thickness_lambda >= h_n)
    t = np.maximum(b_known, nb.max(np.where(eligible, t_n, 0), 0))

    same = reduced & (t_n == nb.spread(t))
    pred, h_pred = nb.lowest(h_n, same, HOPS_UNKNOWN + 1)
    centre = t == b_known
    h = np.where(centre, 0, np.where(pred >= 0, h_pred + 1, t + p.thickness_lambda + 1))
    pred = np.where(centre, -1, pred)

    ema = p.thickness_ema * view.own.thickness_ema + (1 - p.thickness_ema) * t
    return ThicknessState(b.astype(np.int32), t.astype(np.int32), h.astype(np.int32), ema, pred)


def compression_force(
    view: LocalView, nb: Neighbourhood, state: ThicknessState, large: np.ndarray
) -> np.ndarray:
    """(B, 2) hops, ema(t) * unit(q_pred) for robots of large boundaries with t > 1."""
    active = large & (state.thickness > 1) & (state.pred >= 0)
    toward = at(nb.direction, state.pred)
    return np.where(active[:, None], state.ema[:, None] * toward, 0.0)
