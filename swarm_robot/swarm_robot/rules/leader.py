"""Leader forces (paper, Section III-B).

Per leader l every robot keeps three public variables along a minimum-hop tree:
    d_l(r)  = 0 for the leader, else 1 + min_{n in N_r} d_l(n); pred_l(r) the minimising
              neighbour (ties broken by the smaller id);
    v_l(r)  = the leader's own velocity for the leader, else v_l(pred) rotated into r's frame;
    u_l(r)  = unit direction toward pred if pred is the leader, else
              normalise((1 - m) q_pred / |q_pred| + m u_l(pred)), m = direction_merge.
The force toward leader l blends velocity matching into pursuit as hops grow,
    c_l(r) = (1 - w) v_l + w |v_l| u_l,   w = min(d_l / pursuit_hops, 1),
and leaders are combined as sum_l c_l d_l^-k / sum_l' d_l'^-k (the paper: k = 1).
A leader with n < help_neighbours neighbours emits help_neighbours - n; the signal decays by
help_decay per hop down the tree and pulls robots along u_l.
"""

from __future__ import annotations

import math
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
class LeaderState:
    """In the Broadcast layout, one column per leader l: hops (B, L) int32; velocity,
    direction (B, L, 2) in the own frame; help (B, L)."""

    hops: np.ndarray
    velocity: np.ndarray
    direction: np.ndarray
    help: np.ndarray

    def public(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(leader_hops, leader_velocity, leader_direction, help), as broadcast."""
        return self.hops, self.velocity, self.direction, self.help


def propagate(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> LeaderState:
    """The three public variables per leader, and the help signal."""
    table, rows = view.heard.table_rows()
    return LeaderState(
        *propagate_kernel(
            nb.start,
            nb.count,
            nb.x,
            nb.y,
            nb.distance,
            nb.turn_cos,
            nb.turn_sin,
            view.neighbour_id,
            table.leader_hops,
            table.leader_velocity,
            table.leader_direction,
            table.help,
            rows,
            view.leader,
            view.velocity,
            p.max_hops,
            p.direction_merge,
            p.help_decay,
            p.help_neighbours,
        )
    )


@kernel
def propagate_kernel(
    start: np.ndarray,
    count: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    distance: np.ndarray,
    turn_cos: np.ndarray,
    turn_sin: np.ndarray,
    neighbour_id: np.ndarray,
    heard_hops: np.ndarray,
    heard_velocity: np.ndarray,
    heard_direction: np.ndarray,
    heard_help: np.ndarray,
    rows: np.ndarray,
    leader: np.ndarray,
    velocity: np.ndarray,
    max_hops: int,
    merge: float,
    decay: float,
    help_neighbours: int,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(hops (B, L) int32, velocity (B, L, 2), direction (B, L, 2), help (B, L)): per robot
    and leader, the minimum-hop predecessor (heard hops below min(max_hops, unknown), the
    smaller id on ties) and what it passes down, turned into the own frame."""
    robots, leaders = start.shape[0], heard_hops.shape[1]
    limit = min(max_hops, HOPS_UNKNOWN)
    hops = np.full((robots, leaders), HOPS_UNKNOWN, np.int32)
    out_velocity = np.zeros((robots, leaders, 2))
    out_direction = np.zeros((robots, leaders, 2))
    out_help = np.zeros((robots, leaders))
    pred, best = np.empty(leaders, np.int64), np.empty(leaders, np.int64)
    for r in range(robots):
        first, n = start[r], count[r]
        pred[:], best[:] = -1, NO_KEY
        for e in range(first, first + n):  # per leader, the first link of the lowest key
            row, tie = rows[e], neighbour_id[e]
            for lead in range(leaders):
                heard = int(heard_hops[row, lead])
                key = hop_key(heard, tie) if heard < limit else NO_KEY
                if key < best[lead]:
                    pred[lead], best[lead] = e, key
        for lead in range(leaders):
            if leader[r] == lead:
                hops[r, lead] = 0
                out_velocity[r, lead, 0], out_velocity[r, lead, 1] = velocity[r, 0], velocity[r, 1]
                out_help[r, lead] = max(help_neighbours - n, 0)
                continue
            e = pred[lead]
            if e < 0:
                continue
            hop = best[lead] // ID_SPAN
            if hop + 1 <= max_hops:
                hops[r, lead] = hop + 1
            c, s, row = turn_cos[e], turn_sin[e], rows[e]
            their_x, their_y = heard_velocity[row, lead, 0], heard_velocity[row, lead, 1]
            out_velocity[r, lead, 0] = c * their_x - s * their_y
            out_velocity[r, lead, 1] = s * their_x + c * their_y
            toward_x = unit_component(x[e], distance[e])
            toward_y = unit_component(y[e], distance[e])
            if hop == 0:
                out_direction[r, lead, 0], out_direction[r, lead, 1] = toward_x, toward_y
            else:
                said_x, said_y = heard_direction[row, lead, 0], heard_direction[row, lead, 1]
                merged_x = (1 - merge) * toward_x + merge * (c * said_x - s * said_y)
                merged_y = (1 - merge) * toward_y + merge * (s * said_x + c * said_y)
                norm = math.sqrt(merged_x * merged_x + merged_y * merged_y)
                if norm > 0:
                    out_direction[r, lead, 0] = merged_x / norm
                    out_direction[r, lead, 1] = merged_y / norm
            out_help[r, lead] = decay * heard_help[row, lead]
    return hops, out_velocity, out_direction, out_help


def combination_weights(hops: np.ndarray, p: ControllerParams) -> np.ndarray:
    """(B, L) d_l^-k / sum_l' d_l'^-k over the leaders a robot knows (zero for the rest)."""
    return combination_kernel(hops, p.leader_exponent)


@kernel
def combination_kernel(hops: np.ndarray, exponent: float) -> np.ndarray:
    """(B, L) the combination weights of the hop counts (B, L), summed leader by leader."""
    weight = np.zeros(hops.shape)
    for r in range(hops.shape[0]):
        total = 0.0
        for lead in range(hops.shape[1]):
            if 0 < hops[r, lead] < HOPS_UNKNOWN:
                hop = float(hops[r, lead])
                weight[r, lead] = 1.0 / hop if exponent == 1.0 else hop**-exponent
                total += weight[r, lead]
        if total > 0:
            for lead in range(hops.shape[1]):
                weight[r, lead] /= total
    return weight


def leader_force(state: LeaderState, p: ControllerParams) -> np.ndarray:
    """(B, 2) m/s, sum_l c_l(r) weight_l(r) (summed leader by leader)."""
    return leader_kernel(
        state.hops,
        state.velocity,
        state.direction,
        combination_kernel(state.hops, p.leader_exponent),
        p.pursuit_hops,
    )


@kernel
def leader_kernel(
    hops: np.ndarray,
    velocity: np.ndarray,
    direction: np.ndarray,
    weight: np.ndarray,
    pursuit_hops: float,
) -> np.ndarray:
    """(B, 2) m/s, sum_l weight_l ((1 - w) v_l + w |v_l| u_l), w = min(d_l / pursuit_hops, 1)."""
    force = np.zeros((hops.shape[0], 2))
    for r in range(hops.shape[0]):
        for lead in range(hops.shape[1]):
            pursuit = min(max(hops[r, lead] / pursuit_hops, 0.0), 1.0)
            vx, vy = velocity[r, lead, 0], velocity[r, lead, 1]
            gain = pursuit * math.sqrt(vx * vx + vy * vy)
            force[r, 0] += weight[r, lead] * ((1 - pursuit) * vx + gain * direction[r, lead, 0])
            force[r, 1] += weight[r, lead] * ((1 - pursuit) * vy + gain * direction[r, lead, 1])
    return force


@kernel
def help_kernel(help_signal: np.ndarray, direction: np.ndarray) -> np.ndarray:
    """(B, 2) sum_l help_l u_l, summed leader by leader."""
    force = np.zeros((help_signal.shape[0], 2))
    for r in range(help_signal.shape[0]):
        for lead in range(help_signal.shape[1]):
            force[r, 0] += help_signal[r, lead] * direction[r, lead, 0]
            force[r, 1] += help_signal[r, lead] * direction[r, lead, 1]
    return force


def help_force(state: LeaderState) -> np.ndarray:
    """(B, 2) sum_l help_l u_l: toward leaders that have too few neighbours."""
    return help_kernel(state.help, state.direction)
