"""Demand flow: spare robots of the thick parts move toward the thin parts that need them.

A robot with a tense critical link (swarm_robot.rules.critical) asks for help; the request spreads
hop by hop, weakening by a factor g (demand_decay) per hop, and by g_c (demand_chain_decay)
through robots that hold a critical link themselves (a thin chain can only pass it on),

    D(r) = 1 if r is tense, else g_r max_{n in N_r} D(n),  g_r = g_c if r holds a critical
    link, else g                                              (D(n): n's broadcast, <= 1),

g = 0.9 and g_c = 1: a thin arm passes the request on undiminished to the thick part behind
it, however long the arm is (with g_c = g a request faded to 0.9^30 = 0.04 on its way down a
30-robot arm, and the trunk's spare robots never came),

and a robot that holds no critical link and has no leader neighbour, so that it can leave
its place without cutting anything, moves toward its neighbour of highest demand,

    f_r = w D(r) q_n* / |q_n*|,   n* = argmax_n D(n)   (m/s, w = weight_demand).
"""

from __future__ import annotations

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules.critical import CriticalState
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel


@kernel
def demand_kernel(
    heard: np.ndarray,
    rows: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    distance: np.ndarray,
    start: np.ndarray,
    count: np.ndarray,
    tense: np.ndarray,
    chain: np.ndarray,
    free: np.ndarray,
    decay: float,
    chain_decay: float,
    weight: float,
) -> tuple[np.ndarray, np.ndarray]:
    """(B,) D(r) and (B, 2) m/s the pull of the free robots toward their neediest neighbour;
    link e heard row rows[e] of the broadcasts' demand `heard` (n,)."""
    robots = start.shape[0]
    demand = np.zeros(robots)
    force = np.zeros((robots, 2))
    for b in range(robots):
        best, at = 0.0, -1
        for e in range(start[b], start[b] + count[b]):
            if heard[rows[e]] > best:
                best, at = heard[rows[e]], e
        best = min(best, 1.0)
        demand[b] = 1.0 if tense[b] else (chain_decay if chain[b] else decay) * best
        if free[b] and at >= 0 and distance[at] > 0.0:
            pull = weight * demand[b]
            force[b, 0] = pull * x[at] / distance[at]
            force[b, 1] = pull * y[at] / distance[at]
    return demand, force


def demand_flow(
    view: LocalView, nb: Neighbourhood, crit: CriticalState, p: ControllerParams
) -> tuple[np.ndarray, np.ndarray]:
    """((B,) demand to broadcast, (B, 2) m/s pull of the robots free to move)."""
    free = ~crit.has_critical & ~crit.leader_near & (view.leader < 0)
    table, rows = view.heard.table_rows()
    return demand_kernel(
        table.demand,
        rows,
        nb.x,
        nb.y,
        nb.distance,
        nb.start,
        nb.count,
        crit.tense,
        crit.has_critical,
        free,
        p.demand_decay,
        p.demand_chain_decay,
        p.weight_demand,
    )
