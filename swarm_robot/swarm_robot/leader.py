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

from dataclasses import dataclass

import numpy as np

from swarm_robot.local_view import HOPS_UNKNOWN, LocalView
from swarm_robot.neighbourhood import Neighbourhood, at, rotate, unit
from swarm_robot.params import ControllerParams


@dataclass
class LeaderState:
    """hops: (B, L) int32; velocity, direction: (B, L, 2) own frame; help: (B, L)."""

    hops: np.ndarray
    velocity: np.ndarray
    direction: np.ndarray
    help: np.ndarray


def hop_tree(
    view: LocalView, nb: Neighbourhood, p: ControllerParams
) -> tuple[np.ndarray, np.ndarray]:
    """(B, L) hop counts and (B, L) predecessor link (-1 for leaders and unreached robots)."""
    heard = view.heard.leader_hops.astype(np.int64)
    known = heard < min(p.max_hops, HOPS_UNKNOWN)
    pred = nb.argmin(nb.tie_key(np.where(known, heard, 0)), known)
    best = at(heard, pred, 0, np.arange(heard.shape[1]))
    hops = np.where(pred >= 0, best + 1, HOPS_UNKNOWN)
    hops = np.where(hops > p.max_hops, HOPS_UNKNOWN, hops)
    robot = np.nonzero(view.leader >= 0)[0]
    hops[robot, view.leader[robot]] = 0
    pred[robot, view.leader[robot]] = -1
    return hops.astype(np.int32), pred


def propagate(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> LeaderState:
    """The three public variables per leader, and the help signal."""
    hops, pred = hop_tree(view, nb, p)
    column = np.arange(hops.shape[1])[None, :]
    heard = view.heard
    turn = at(view.rel_heading, pred)
    velocity = rotate(at(heard.leader_velocity, pred, 0, column), turn)
    toward = at(nb.direction, pred)
    pred_is_leader = (at(heard.leader_hops, pred, -1, column) == 0)[..., None]
    merged = unit(
        (1 - p.direction_merge) * toward
        + p.direction_merge * rotate(at(heard.leader_direction, pred, 0, column), turn)
    )
    direction = np.where(pred_is_leader, toward, merged)
    help_signal = p.help_decay * at(heard.help, pred, 0, column)

    robot = np.nonzero(view.leader >= 0)[0]
    own = view.leader[robot]
    velocity[robot, own] = view.velocity[robot]
    direction[robot, own] = 0.0
    help_signal[robot, own] = np.maximum(p.help_neighbours - nb.count[robot], 0)
    return LeaderState(hops, velocity, direction, help_signal)


def combination_weights(hops: np.ndarray, p: ControllerParams) -> np.ndarray:
    """(B, L) d_l^-k / sum_l' d_l'^-k over the leaders a robot knows (zero for the rest)."""
    known = (hops > 0) & (hops < HOPS_UNKNOWN)
    inverse = np.where(known, np.maximum(hops, 1).astype(float) ** -p.leader_exponent, 0.0)
    total = inverse.sum(axis=1, keepdims=True)
    return np.divide(inverse, total, out=np.zeros_like(inverse), where=total > 0)


def leader_force(state: LeaderState, p: ControllerParams) -> np.ndarray:
    """(B, 2) m/s, sum_l c_l(r) weight_l(r)."""
    pursuit = np.clip(state.hops / p.pursuit_hops, 0.0, 1.0)[..., None]
    speed = np.linalg.norm(state.velocity, axis=-1, keepdims=True)
    c = (1 - pursuit) * state.velocity + pursuit * speed * state.direction
    return (combination_weights(state.hops, p)[..., None] * c).sum(axis=1)


def help_force(state: LeaderState) -> np.ndarray:
    """(B, 2) sum_l help_l u_l: toward leaders that have too few neighbours."""
    return (state.help[..., None] * state.direction).sum(axis=1)
