"""Parameters of the controller and the strategy presets Base, Leader and All.

Defaults follow the paper (Krupke et al., IROS 2015) and, where it is silent, the values of its
authors' simulator (see the package README for the few places where we differ on purpose).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_robot.schema import ConfigError, Limit, Relation, Schema

STRATEGIES = ("base", "leader", "all", "stretch")
"""The strategies (controller presets); the one list every entry point offers."""


@dataclass(frozen=True)
class ControllerParams:
    """Every weight and threshold of the controller.

    Geometry
        radio_range: m, neighbours are closer than this.
        robot_radius: m.
        max_speed: m/s, the command is capped at this length.
    Combination: v_cmd = inertia * v + (1 - inertia) * sum_k weight_k * f_k (m/s).
        inertia: share of the current velocity kept (Olfati-Saber modified).
        command_smoothing: share of the last command kept (swarm_robot.rules.smoothing; 0 = off).
        tick_rate: Hz, ticks per second (turns odometry's rate into a per-tick turn).
    Olfati-Saber flocking
        flock_eps: sigma-norm epsilon; flock_a, flock_b: action function gains (a <= b);
        flock_h: bump plateau (default robot_radius / radio_range);
        flock_distance: m, desired lattice distance d; flock_unit: m, the length unit of the
        sigma-norm (see swarm_robot.rules.flocking).
        weight_flocking, weight_consensus: weights of the lattice term and the velocity
        consensus (averaged over neighbours).
    Boundary detection (McLurkin and Demaine)
        open_angle: rad, a gap between bearing-consecutive neighbours wider than this is open.
        angle_smoothing: share of the own open-sector angle in the running boundary average.
        small_hole_tolerance: rad, a boundary whose average angle is below pi minus this is a
        small hole and ignored.
    Boundary tension (Lee and McLurkin): weight_tension.
    Leader forces
        pursuit_hops: hops at which velocity matching has fully become pursuit.
        direction_merge: share of the predecessor's leader direction in the merged direction.
        leader_exponent: the combination weight is d_l^-exponent / sum d_l'^-exponent.
        help_neighbours: a leader with fewer neighbours emits help = help_neighbours - n.
        help_decay: factor per hop. weight_leader, weight_help. max_hops: beyond it, unknown.
        leader_on_boundary: leader forces act on boundary robots too (the paper's simulator
        applied them off the boundary only).
    Thickness contraction
        thickness_lambda: the lambda of t(r) (hops); thickness_ema: EMA factor of t(r);
        weight_thickness: m/s per hop of smoothed thickness.
    Density
        density_target: robots/m^2; close_range: m, neighbours closer weigh close_weight.
        weight_density.
    Critical-link tension (swarm_robot.rules.critical; strategy stretch)
        critical_share: a neighbour k closes a triangle over link j when |q_k - q_j| < share *
        radio_range; critical_slack: share of radio_range beyond which a critical link is
        tense; critical_gain: m/s, K of the pull K (d - c R) / (R - d); critical_cap: m/s, the
        pull's cap per link.
    Demand flow (swarm_robot.rules.demand; strategy stretch)
        demand_decay: factor per hop; demand_chain_decay: factor per hop through robots that
        hold a critical link; weight_demand: m/s at demand 1.
    Stages
        use_leader, use_thickness, use_density: the mechanisms beyond Base (the paper's);
        use_critical, use_demand: beyond the paper (strategy stretch).
        warmup_ticks: ticks at the start with only flocking, boundary and density forces.
    """

    radio_range: float = 1.2
    robot_radius: float = 0.05
    max_speed: float = 1.0
    inertia: float = 0.8
    command_smoothing: float = 0.8
    tick_rate: int = 60
    flock_eps: float = 1.0
    flock_a: float = 5.0
    flock_b: float = 8.0
    flock_h: float = 0.05 / 1.2
    flock_distance: float = 0.6
    flock_unit: float = 0.1
    weight_flocking: float = 0.1
    weight_consensus: float = 1.0
    open_angle: float = np.pi - 0.05
    angle_smoothing: float = 0.1
    small_hole_tolerance: float = np.pi / 8
    weight_tension: float = 5.0
    pursuit_hops: float = 5.0
    direction_merge: float = 0.2
    leader_exponent: float = 1.0
    help_neighbours: int = 3
    help_decay: float = 0.8
    weight_leader: float = 1.0
    weight_help: float = 0.3
    leader_on_boundary: bool = True
    max_hops: int = 1000
    thickness_lambda: int = 2
    thickness_ema: float = 0.98
    weight_thickness: float = 0.05
    density_target: float = 3.0
    close_range: float = 0.15
    close_weight: float = 2.0
    weight_density: float = 1.0
    critical_share: float = 0.95
    critical_slack: float = 0.8
    critical_gain: float = 0.5
    critical_cap: float = 1.0
    demand_decay: float = 0.9
    demand_chain_decay: float = 1.0
    weight_demand: float = 0.5
    use_leader: bool = True
    use_thickness: bool = True
    use_density: bool = True
    use_critical: bool = False
    use_demand: bool = False
    warmup_ticks: int = 100

    def __post_init__(self) -> None:
        SCHEMA.validate(self)

    @classmethod
    def preset(cls, strategy: str, **overrides: object) -> ControllerParams:
        """The paper's strategies: base = flocking + boundary + tension; leader = base +
        leader forces; all = leader + thickness contraction + density; and ours: stretch =
        all + critical-link tension + demand flow."""
        if strategy not in STRATEGIES:
            raise ConfigError(
                "strategy", f"{strategy!r} not allowed; must be one of {', '.join(STRATEGIES)}"
            )
        stages = {
            "base": (False, False, False, False),
            "leader": (True, False, False, False),
            "all": (True, True, True, False),
            "stretch": (True, True, True, True),
        }[strategy]
        base = cls(
            use_leader=stages[0],
            use_thickness=stages[1],
            use_density=stages[2],
            use_critical=stages[3],
            use_demand=stages[3],
        )
        return base.replace(**overrides)

    def replace(self, **overrides: object) -> ControllerParams:
        """Copy with some keys changed (unknown keys refused), validated."""
        return SCHEMA.build(overrides, base=self)


def _share(unit: str = "") -> Limit:
    return Limit(unit=unit, low=0, high=1)


def _positive(unit: str = "") -> Limit:
    return Limit(unit=unit, low=0, open_low=True)


def _a_below_b(p: ControllerParams) -> str | None:
    return None if p.flock_a <= p.flock_b else f"<= flock_b ({p.flock_b})"


def _lattice_in_range(p: ControllerParams) -> str | None:
    return None if p.flock_distance < p.radio_range else f"< radio_range ({p.radio_range})"


LIMITS = {
    "radio_range": _positive("m"),
    "robot_radius": _positive("m"),
    "max_speed": _positive("m/s"),
    "tick_rate": Limit(unit="Hz", low=1),
    "inertia": _share(),
    "command_smoothing": Limit(low=0, high=1, open_high=True),
    "flock_eps": _positive(),
    "flock_a": _positive(),
    "flock_b": _positive(),
    "flock_h": _share(),
    "flock_distance": _positive("m"),
    "flock_unit": _positive("m"),
    "open_angle": Limit(unit="rad", low=0),
    "angle_smoothing": _share(),
    "small_hole_tolerance": Limit(unit="rad", low=0),
    "pursuit_hops": _positive("hops"),
    "direction_merge": _share(),
    "help_neighbours": Limit(low=0),
    "help_decay": _share(),
    "max_hops": Limit(unit="hops", low=1),
    "thickness_lambda": Limit(unit="hops", low=0),
    "thickness_ema": _share(),
    "weight_thickness": Limit(unit="m/s per hop"),
    "density_target": _positive("robots/m^2"),
    "close_range": Limit(unit="m", low=0),
    "warmup_ticks": Limit(unit="ticks", low=0),
    "critical_share": _share(),
    "critical_slack": _share(),
    "critical_gain": Limit(unit="m/s", low=0),
    "critical_cap": Limit(unit="m/s", low=0),
    "demand_decay": _share(),
    "demand_chain_decay": _share(),
    "weight_demand": Limit(unit="m/s", low=0),
}
"""Units and ranges; a field not listed takes any finite number (or integer, or bool)."""

SCHEMA = Schema(
    ControllerParams,
    LIMITS,
    (Relation("flock_a", _a_below_b), Relation("flock_distance", _lattice_in_range)),
)
