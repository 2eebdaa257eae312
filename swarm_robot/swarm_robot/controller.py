"""The controller: one tick of every robot's local rules, a weighted sum of local forces.

    v_cmd = inertia * v + (1 - inertia) * ( w_f u_flock + w_t f_tension                 Base
                                          + [off boundary] (w_l f_leader + w_h f_help)  Leader
                                          + w_c f_compression + [off boundary] w_d f_density )  All

optionally low-passed with the last command (`smoothing`), capped at max_speed. The input is
a batch of local views; the output is a command in each robot's own frame and its new
broadcast. There is no other state: what a robot remembers is what it broadcast last tick
(`LocalView.own`, its last command included).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_robot import boundary, density, leader, thickness
from swarm_robot.flocking import flocking_force
from swarm_robot.gabriel import gabriel_links
from swarm_robot.local_view import Broadcast, LocalView
from swarm_robot.neighbourhood import Neighbourhood, kernel
from swarm_robot.params import ControllerParams
from swarm_robot.smoothing import smoothed
from swarm_robot.tension import tension_force

_LARGEST = float(np.finfo(np.float64).max)
"""What np.nan_to_num makes of an infinite command component (with its sign)."""


@dataclass
class Decision:
    """command: (B, 2) m/s body frame; broadcast: B rows; ignored: (B,) malformed links dropped."""

    command: np.ndarray
    broadcast: Broadcast
    ignored: np.ndarray


def step(view: LocalView, p: ControllerParams) -> Decision:
    """Every robot of the batch decides its motion and its public variables for this tick."""
    view = view.compiled_layout()
    valid = view.heard.valid_rows()
    ignored = np.bincount(view.edge_robot[~valid], minlength=view.robots)
    if not valid.all():
        view = view.only_links(valid)
    nb = Neighbourhood(view)
    warm = view.tick < p.warmup_ticks
    out = Broadcast.initial(view.robots, view.own.leaders)
    out.velocity = view.velocity.copy()

    edge = boundary.detect(view, nb, p)
    out.boundary, out.boundary_angle, out.large_boundary = edge.boundary, edge.angle, edge.large
    inner = (~edge.boundary)[:, None]
    force = flocking_force(view, nb, p) + p.weight_tension * tension_force(view, edge)

    if p.use_leader:
        lead = leader.propagate(view, nb, p)
        out.leader_hops, out.leader_velocity, out.leader_direction, out.help = lead.public()
        if not warm:
            pull = p.weight_leader * leader.leader_force(
                lead, p
            ) + p.weight_help * leader.help_force(lead)
            force += pull if p.leader_on_boundary else np.where(inner, pull, 0.0)

    if p.use_thickness:
        reduced = gabriel_links(view, nb)
        thick = thickness.thickness(view, nb, reduced, edge.large, p)
        out.boundary_hops, out.thickness = thick.boundary_hops, thick.thickness
        out.centre_hops, out.thickness_ema = thick.centre_hops, thick.ema
        if not warm:
            force += p.weight_thickness * thickness.compression_force(view, nb, thick, edge.large)

    if p.use_density:
        out.density_raw = density.raw_density(nb, edge, p)
        out.density = density.averaged_density(view, nb, out.density_raw)
        force += np.where(inner, p.weight_density * density.density_force(view, nb, p), 0.0)

    command = smoothed(view, p.inertia * view.velocity + (1.0 - p.inertia) * force, p)
    out.command = capped(command, p.max_speed)
    return Decision(out.command.copy(), out, ignored)


@kernel
def capped(command: np.ndarray, max_speed: float) -> np.ndarray:
    """(B, 2) m/s, the commands shortened to at most max_speed, nan as 0 and inf as the
    largest float (np.nan_to_num)."""
    out = np.empty(command.shape)
    for r in range(command.shape[0]):
        cx, cy = command[r, 0], command[r, 1]
        speed = math.sqrt(cx * cx + cy * cy)
        if speed > max_speed:
            cx, cy = cx * max_speed / max(speed, 1e-12), cy * max_speed / max(speed, 1e-12)
        for k, value in enumerate((cx, cy)):
            if math.isnan(value):
                value = 0.0
            elif math.isinf(value):
                value = _LARGEST if value > 0 else -_LARGEST
            out[r, k] = value
    return out
