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

from swarm_robot.local_view import HOPS_UNKNOWN, LocalView, at_each
from swarm_robot.neighbourhood import Neighbourhood, turned
from swarm_robot.params import ControllerParams


@dataclass
class LeaderState:
    """Leader-major, one row per leader l: hops (L, B) int32; velocity, direction (2, L, B),
    their x and y in the own frame; help (L, B). `public` gives the Broadcast layout."""

    hops: np.ndarray
    velocity: np.ndarray
    direction: np.ndarray
    help: np.ndarray

    def public(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(leader_hops (B, L), leader_velocity (B, L, 2), leader_direction (B, L, 2),
        help (B, L)), as broadcast."""
        return (
            np.ascontiguousarray(self.hops.T),
            np.ascontiguousarray(self.velocity.transpose(2, 1, 0)),
            np.ascontiguousarray(self.direction.transpose(2, 1, 0)),
            np.ascontiguousarray(self.help.T),
        )


def hop_tree(
    view: LocalView, nb: Neighbourhood, p: ControllerParams
) -> tuple[np.ndarray, np.ndarray]:
    """(L, B) hop counts and (L, B) predecessor link (-1 for leaders and unreached robots)."""
    heard = np.ascontiguousarray(view.heard.leader_hops.T)  # (L, E): one row per leader
    limit = min(p.max_hops, HOPS_UNKNOWN)
    pred, best = nb.lowest(heard, heard < limit, limit)
    hops = np.where(pred >= 0, best.astype(np.int64) + 1, HOPS_UNKNOWN)
    hops = np.where(hops > p.max_hops, HOPS_UNKNOWN, hops)
    robot = np.nonzero(view.leader >= 0)[0]
    hops[view.leader[robot], robot] = 0
    pred[view.leader[robot], robot] = -1
    return hops.astype(np.int32), pred


def propagate(view: LocalView, nb: Neighbourhood, p: ControllerParams) -> LeaderState:
    """The three public variables per leader, and the help signal."""
    hops, pred = hop_tree(view, nb, p)
    c, s, *toward = at_each((nb.turn_cos, nb.turn_sin, *nb.direction_xy), pred, (1, 0, 0, 0))
    toward = np.stack(toward)
    theirs, said, their_hops, their_help = view.heard.at(
        ("leader_velocity", "leader_direction", "leader_hops", "help"),
        pred,
        (0, 0, -1, 0),
        np.arange(hops.shape[0])[:, None],
    )
    velocity = np.stack(turned(theirs[..., 0], theirs[..., 1], c, s))
    m = p.direction_merge
    merged = (1 - m) * toward + m * np.stack(turned(said[..., 0], said[..., 1], c, s))
    norm = np.sqrt(merged[0] * merged[0] + merged[1] * merged[1])
    merged = np.divide(merged, norm, out=np.zeros_like(merged), where=norm > 0)
    direction = np.where(their_hops == 0, toward, merged)
    help_signal = p.help_decay * their_help

    robot = np.nonzero(view.leader >= 0)[0]
    own = view.leader[robot]
    velocity[:, own, robot] = view.velocity[robot].T
    direction[:, own, robot] = 0.0
    help_signal[own, robot] = np.maximum(p.help_neighbours - nb.count[robot], 0)
    return LeaderState(hops, velocity, direction, help_signal)


def combination_weights(hops: np.ndarray, p: ControllerParams) -> np.ndarray:
    """(B, L) d_l^-k / sum_l' d_l'^-k over the leaders a robot knows (zero for the rest)."""
    known = (hops > 0) & (hops < HOPS_UNKNOWN)
    inverse = np.where(known, np.maximum(hops, 1).astype(float) ** -p.leader_exponent, 0.0)
    total = inverse.sum(axis=1, keepdims=True)
    return np.divide(inverse, total, out=np.zeros_like(inverse), where=total > 0)


def leader_force(state: LeaderState, p: ControllerParams) -> np.ndarray:
    """(B, 2) m/s, sum_l c_l(r) weight_l(r) (summed leader by leader)."""
    pursuit = np.clip(state.hops / p.pursuit_hops, 0.0, 1.0)
    vx, vy = state.velocity
    gain = pursuit * np.sqrt(vx * vx + vy * vy)
    c = (1 - pursuit) * state.velocity + gain * state.direction
    weight = combination_weights(np.ascontiguousarray(state.hops.T), p)
    return (np.ascontiguousarray(weight.T) * c).sum(axis=1).T


def help_force(state: LeaderState) -> np.ndarray:
    """(B, 2) sum_l help_l u_l: toward leaders that have too few neighbours."""
    return (state.help * state.direction).sum(axis=1).T
