"""Critical-link tension: hold on to the links whose loss would cut the swarm locally.

Robot r's link to neighbour j is *critical* when no other neighbour k of r is a neighbour of
j as far as r can tell, i.e. no triangle r-j-k closes,

    critical(r, j)  <=>  leader(j)  or  for all k in N_r other than j: |q_k - q_j| >= s R,

(s = critical_share, R = radio range; a link to a leader always counts, so that a leader is
never left on one thread). A critical link longer than c R (c = critical_slack) is *tense* and
pulls r toward j,

    f_r = sum_{j tense} min(K (|q_j| - c R) / (R - |q_j|), cap) q_j / |q_j|      (m/s),

K = critical_gain: zero at c R and growing without bound as the link nears the range, so the
pull wins against a leader's 0.25 m/s exactly where the Olfati-Saber attraction has faded.
A neighbour is a leader iff it broadcasts hop count 0 to some leader.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel


@dataclass
class CriticalState:
    """critical: (E,) bool per link; tense: (B,) bool, r has a tense critical link;
    has_critical: (B,) bool; leader_near: (B,) bool, a neighbour is a leader; force: (B, 2) m/s."""

    critical: np.ndarray
    tense: np.ndarray
    has_critical: np.ndarray
    leader_near: np.ndarray
    force: np.ndarray


@kernel
def critical_kernel(
    x: np.ndarray,
    y: np.ndarray,
    distance: np.ndarray,
    start: np.ndarray,
    count: np.ndarray,
    leader_hops: np.ndarray,
    rows: np.ndarray,
    closing: float,
    slack: float,
    radio_range: float,
    gain: float,
    cap: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per link: critical (E,); per robot: tense, has_critical, leader_near (B,) and the pull
    (B, 2), as the module says. Link e heard row rows[e] of the broadcasts' leader_hops
    (n, L); closing = (s R)^2, slack = c R, all in m."""
    links, robots = x.shape[0], start.shape[0]
    critical = np.zeros(links, np.bool_)
    tense = np.zeros(robots, np.bool_)
    has_critical = np.zeros(robots, np.bool_)
    leader_near = np.zeros(robots, np.bool_)
    force = np.zeros((robots, 2))
    leaders = leader_hops.shape[1]
    closes = np.empty(links, np.bool_)
    for b in range(robots):
        first, last = start[b], start[b] + count[b]
        for e0 in range(first, last, 4):  # links e0..e3; past the last, the last link again
            e1, e2, e3 = min(e0 + 1, last - 1), min(e0 + 2, last - 1), min(e0 + 3, last - 1)
            x0, x1, x2, x3 = x[e0], x[e1], x[e2], x[e3]
            y0, y1, y2, y3 = y[e0], y[e1], y[e2], y[e3]
            c0 = c1 = c2 = c3 = False
            k = first
            while k < last and not (k >= first + 2 and c0 & c1 & c2 & c3):  # mostly 2 rounds
                xk, yk = x[k], y[k]
                c0 |= (k != e0) & ((xk - x0) * (xk - x0) + (yk - y0) * (yk - y0) < closing)
                c1 |= (k != e1) & ((xk - x1) * (xk - x1) + (yk - y1) * (yk - y1) < closing)
                c2 |= (k != e2) & ((xk - x2) * (xk - x2) + (yk - y2) * (yk - y2) < closing)
                c3 |= (k != e3) & ((xk - x3) * (xk - x3) + (yk - y3) * (yk - y3) < closing)
                k += 1
            closes[e0], closes[e1], closes[e2], closes[e3] = c0, c1, c2, c3
    for b in range(robots):
        first, last = start[b], start[b] + count[b]
        near, held = False, False
        for e in range(first, last):
            row = rows[e]
            to_leader = False
            for leader in range(leaders):
                to_leader |= leader_hops[row, leader] == 0
            near |= to_leader
            alone = to_leader or not closes[e]
            critical[e] = alone
            held |= alone
            d = distance[e]
            if alone and d > slack and d > 0.0:
                tense[b] = True
                pull = gain * (d - slack) / max(radio_range - d, 1e-9)
                pull = min(pull, cap)
                force[b, 0] += pull * x[e] / d
                force[b, 1] += pull * y[e] / d
        leader_near[b], has_critical[b] = near, held
    return critical, tense, has_critical, leader_near, force


def critical_links(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> CriticalState:
    """Which links are critical, which robots are tense, and their pull toward tense links."""
    table, rows = view.heard.table_rows()
    closing = (p.critical_share * p.radio_range) ** 2
    critical, tense, has_critical, leader_near, force = critical_kernel(
        nb.x,
        nb.y,
        nb.distance,
        nb.start,
        nb.count,
        table.leader_hops,
        rows,
        closing,
        p.critical_slack * p.radio_range,
        p.radio_range,
        p.critical_gain,
        p.critical_cap,
    )
    return CriticalState(critical, tense, has_critical, leader_near, force)
