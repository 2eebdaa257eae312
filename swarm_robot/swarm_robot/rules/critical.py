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
    for b in range(robots):
        first, last = start[b], start[b] + count[b]
        near, held = False, False
        for e in range(first, last):
            row = rows[e]
            to_leader = False
            for leader in range(leaders):
                to_leader |= leader_hops[row, leader] == 0
            near |= to_leader
            alone, k = True, last if to_leader else first
            while alone and k < last:  # most links close a triangle with the first other link
                dx, dy = x[k] - x[e], y[k] - y[e]
                alone = k == e or not dx * dx + dy * dy < closing
                k += 1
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
