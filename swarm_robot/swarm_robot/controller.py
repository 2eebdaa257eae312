"""The controller: one tick of every robot's local rules, a weighted sum of local forces.

    v_cmd = inertia * v + (1 - inertia) * ( w_f u_flock + w_t f_tension                 Base
                                          + [off boundary] (w_l f_leader + w_h f_help)  Leader
                                          + w_c f_compression + [off boundary] w_d f_density   All
                                          + f_critical + f_demand )                          stretch

optionally low-passed with the last command (`smoothing`), capped at max_speed. The input is
a batch of local views; the output is a command in each robot's own frame and its new
broadcast. There is no other state: what a robot remembers is what it broadcast last tick
(`LocalView.own`, its last command included).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace

import numpy as np

from swarm_robot.local_view import Broadcast, Heard, LocalView
from swarm_robot.params import ControllerParams
from swarm_robot.rules import boundary, critical, demand, density, leader, thickness
from swarm_robot.rules.flocking import flocking_force
from swarm_robot.rules.gabriel import gabriel_links
from swarm_robot.rules.neighbourhood import Neighbourhood, kernel
from swarm_robot.rules.smoothing import smoothed
from swarm_robot.rules.tension import tension_force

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
    ignored = np.zeros(view.robots, np.int64)
    if not valid.all():
        ignored = np.bincount(view.edge_robot[~valid], minlength=view.robots)
        view = view.only_links(valid)
    nb = Neighbourhood(view)
    warm = view.tick < p.warmup_ticks
    out = SimpleNamespace(velocity=view.velocity.copy())

    edge = boundary.detect(view, nb, p)
    out.boundary, out.boundary_angle, out.large_boundary = edge.boundary, edge.angle, edge.large
    forces = Forces()
    forces.group()
    forces.add(flocking_force(view, nb, p), 1.0)
    forces.add(tension_force(view, edge), p.weight_tension)

    if p.use_leader:
        lead = leader.propagate(view, nb, p)
        out.leader_hops, out.leader_velocity, out.leader_direction, out.help = lead.public()
        if not warm:
            forces.group(inner_only=not p.leader_on_boundary)
            forces.add(leader.leader_force(lead, p), p.weight_leader)
            forces.add(leader.help_force(lead), p.weight_help)

    if p.use_thickness:
        reduced = gabriel_links(view, nb)
        thick = thickness.thickness(view, nb, reduced, edge.large, p)
        out.boundary_hops, out.thickness = thick.boundary_hops, thick.thickness
        out.centre_hops, out.thickness_ema = thick.centre_hops, thick.ema
        if not warm:
            forces.group()
            forces.add(thickness.compression_force(view, nb, thick, edge.large), p.weight_thickness)

    if p.use_density:
        out.density_raw = density.raw_density(nb, edge, p)
        out.density = density.averaged_density(view, nb, out.density_raw)
        forces.group(inner_only=True)
        forces.add(density.density_force(view, nb, p), p.weight_density)

    if p.use_critical or p.use_demand:
        crit = critical.critical_links(view, nb, p)
        if p.use_critical and not warm:
            forces.group()
            forces.add(crit.force, 1.0)
        if p.use_demand:
            out.demand, pull = demand.demand_flow(view, nb, crit, p)
            if not warm:
                forces.group()
                forces.add(pull, 1.0)

    out.command = decide(
        view.velocity,
        np.array(forces.terms),
        np.array(forces.weights),
        np.array(forces.term_group),
        np.array(forces.inner_only),
        edge.boundary,
        view.own.command,
        view.omega,
        p.inertia,
        p.command_smoothing,
        float(p.tick_rate),
        p.max_speed,
    )
    said = Broadcast.initial(view.robots, view.own.leaders, **vars(out))
    return Decision(out.command.copy(), said, ignored)


def warm_up(leaders: int, p: ControllerParams) -> None:
    """Decide once for a made-up batch (four robots on a square, robot 0 leader 0, past the
    warm-up ticks), so that every kernel `p` needs is compiled or loaded from numba's cache
    now and not at the first real tick (a robots node does this before it joins)."""
    corners = np.array([[0.0, 0.0], [0.6, 0.0], [0.6, 0.6], [0.0, 0.6]])
    receiver, sender = np.nonzero(~np.eye(4, dtype=bool))
    rel_pos = corners[sender] - corners[receiver]
    own = Broadcast.initial(4, leaders)
    view = LocalView(
        velocity=np.zeros((4, 2)),
        omega=np.zeros(4),
        leader=np.array([0, -1, -1, -1]),
        leader_command=np.zeros((4, 2)),
        own=own,
        edge_robot=receiver,
        neighbour_id=sender,
        rel_pos=rel_pos,
        rel_heading=np.zeros(receiver.size),
        heard=Heard(own, sender),
        tick=p.warmup_ticks,
    )
    step(view, p)


@dataclass
class Forces:
    """The weighted forces f_k (B, 2) of one tick, in groups: the weighted terms of a group are
    summed, then the group is added to the total, for robots off the boundary only if the group
    is `inner_only` (the order of these sums is part of the result, down to the last bit)."""

    terms: list[np.ndarray] = field(default_factory=list)
    weights: list[float] = field(default_factory=list)
    term_group: list[int] = field(default_factory=list)
    inner_only: list[bool] = field(default_factory=list)

    def group(self, inner_only: bool = False) -> None:
        """Start a group; the next `add`s belong to it."""
        self.inner_only.append(inner_only)

    def add(self, force: np.ndarray, weight: float) -> None:
        """weight * force, (B, 2), in the current group."""
        self.terms.append(force)
        self.weights.append(weight)
        self.term_group.append(len(self.inner_only) - 1)


@kernel
def decide(
    velocity: np.ndarray,
    terms: np.ndarray,
    weights: np.ndarray,
    term_group: np.ndarray,
    inner_only: np.ndarray,
    boundary: np.ndarray,
    last: np.ndarray,
    omega: np.ndarray,
    inertia: float,
    smoothing: float,
    tick_rate: float,
    max_speed: float,
) -> np.ndarray:
    """(B, 2) m/s, the commands: inertia * v + (1 - inertia) * the sum of the groups of the
    weighted `terms` (K, B, 2) (`Forces`), low-passed with the last command (`smoothing`) and
    capped at max_speed; nan as 0 and inf as the largest float (np.nan_to_num)."""
    command = np.empty(velocity.shape)
    count = term_group.shape[0]
    for r in range(velocity.shape[0]):
        total_x, total_y, part_x, part_y = 0.0, 0.0, 0.0, 0.0
        for k in range(count):
            term_x, term_y = weights[k] * terms[k, r, 0], weights[k] * terms[k, r, 1]
            g = term_group[k]
            if k == 0 or g != term_group[k - 1]:
                part_x, part_y = term_x, term_y
            else:
                part_x, part_y = part_x + term_x, part_y + term_y
            if k < count - 1 and term_group[k + 1] == g:
                continue
            if g == term_group[0]:
                total_x, total_y = part_x, part_y
            elif inner_only[g] and boundary[r]:
                total_x, total_y = total_x + 0.0, total_y + 0.0
            else:
                total_x, total_y = total_x + part_x, total_y + part_y
        cx = inertia * velocity[r, 0] + (1.0 - inertia) * total_x
        cy = inertia * velocity[r, 1] + (1.0 - inertia) * total_y
        if smoothing != 0.0:
            cx, cy = smoothed(cx, cy, last[r, 0], last[r, 1], omega[r] / tick_rate, smoothing)
        command[r, 0], command[r, 1] = capped(cx, cy, max_speed)
    return command


@kernel
def capped(cx: float, cy: float, max_speed: float) -> tuple[float, float]:
    """The command (cx, cy) m/s shortened to at most max_speed, then np.nan_to_num'd."""
    speed = math.sqrt(cx * cx + cy * cy)
    if speed > max_speed:
        cx, cy = cx * max_speed / max(speed, 1e-12), cy * max_speed / max(speed, 1e-12)
    return finite(cx), finite(cy)


@kernel
def finite(value: float) -> float:
    """np.nan_to_num of one number: nan as 0, +-inf as the largest float of that sign."""
    if math.isnan(value):
        return 0.0
    if math.isinf(value):
        return _LARGEST if value > 0 else -_LARGEST
    return value
