"""Trial configuration: everything one trial needs from the world side, validated.

A ``Scenario`` is a frozen dataclass whose keys, units and allowed values are its ``SCHEMA``
(swarm_robot.schema). Every constructor path (direct, ``from_dict``, ``from_yaml``,
``replace``) runs the same validation and raises ``ConfigError`` naming the offending key and
its allowed values. Defaults follow the authors' simulator (see
/work/shared/notes/reference-simulator-facts.md); the turning limits are our choice for an
r-one-like robot (documented per key in ``LIMITS``).
"""

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from swarm_robot.params import STRATEGIES
from swarm_robot.schema import ConfigError as ConfigError  # the one error type, re-exported
from swarm_robot.schema import Limit, Relation, Schema, dump_yaml, load_yaml
from swarm_world.leaders import TRAJECTORIES

MAX_ROBOTS = 10_000
"""Robots per trial at most: a tick of the headless engine takes ~0.17 s at 10,000 robots
on one core (linear in the robots), so a 600 s trial already takes ~1.7 h."""


@dataclasses.dataclass(frozen=True)
class Scenario:
    """World-side parameters of one trial (units and meaning in ``LIMITS``)."""

    robots: int = 400
    leaders: int = 5
    failure_rate: float = 0.0
    seed: int = 0
    radio_range: float = 1.2
    robot_radius: float = 0.05
    tick_rate: int = 60
    arena: float = 0.0
    warmup_ticks: int = 100
    leader_speed: float = 0.25
    leader_trajectory: str = "radial"
    leader_params: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    max_time: float = 600.0
    max_speed: float = 1.0
    max_accel: float = 0.03
    max_brake: float = 0.3
    max_turn_rate: float = 2.0 * math.pi
    max_turn_accel: float = 0.2 * math.pi
    turn_gain: float = 10.0
    drive_angle: float = 0.1 * math.pi
    speed_noise: float = 0.05
    turn_noise: float = 0.1
    bearing_noise: float = 0.0
    distance_noise: float = 0.0
    heading_noise: float = 0.0
    message_loss: float = 0.0
    neighbour_timeout: int = 3
    strategy: str = "all"

    @property
    def placement_side(self) -> float:
        """m, side of the placement square: `arena`, or 10 m x sqrt(robots / 400) for 0."""
        return self.arena if self.arena > 0 else 10.0 * math.sqrt(self.robots / 400)

    def __post_init__(self) -> None:
        SCHEMA.validate(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Scenario":
        """Scenario from a mapping; keys not given keep their defaults."""
        return SCHEMA.build(d)

    @classmethod
    def from_yaml(cls, path: str | Path) -> "Scenario":
        """Scenario from a YAML file holding one mapping (an empty file gives the defaults)."""
        data = load_yaml(path, "scenario file")
        return cls.from_dict({} if data is None else data)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of all keys (YAML-serialisable; from_dict inverts it)."""
        d = dataclasses.asdict(self)
        d["leader_params"] = dict(self.leader_params)
        return d

    def to_yaml(self, path: str | Path) -> None:
        """Write all keys to a YAML file that from_yaml reads back to an equal Scenario."""
        Path(path).write_text(dump_yaml(self.to_dict()), encoding="utf-8")

    def replace(self, **changes: Any) -> "Scenario":
        """Copy with some keys changed, validated like from_dict."""
        return SCHEMA.build(changes, base=self)


def _leaders_within_robots(s: Scenario) -> str | None:
    return None if s.leaders <= s.robots else f"<= robots ({s.robots})"


def _range_above_bodies(s: Scenario) -> str | None:
    return None if s.radio_range > 2 * s.robot_radius else "> 2 * robot_radius"


def _trajectory_accepts_params(s: Scenario) -> str | None:
    """The leader trajectory factory must accept the scenario's leader_params."""
    try:
        TRAJECTORIES[s.leader_trajectory](s.leaders, s.leader_speed, **s.leader_params)
    except (TypeError, ValueError) as exc:
        return f"accepted by {s.leader_trajectory!r} ({exc})"
    return None


def _positive(doc: str, unit: str = "", **more: Any) -> Limit:
    return Limit(doc, unit, low=0.0, open_low=True, **more)


LIMITS = {
    "robots": Limit("number of robots, including the leaders", low=1, high=MAX_ROBOTS),
    "leaders": Limit("robots 0..leaders-1 are the leaders", low=1),
    "failure_rate": Limit(
        "probability that a robot fails within one simulated second", "1/s", low=0, high=1
    ),
    "seed": Limit("root of all random streams of the trial", low=0),
    "radio_range": _positive("radio range, centre to centre, strictly less", "m"),
    "robot_radius": _positive("robot radius", "m"),
    "tick_rate": Limit("ticks per simulated second", "Hz", low=1),
    "arena": Limit(
        "side of the placement square at the origin; 0: 400 robots per 100 m^2", "m", low=0
    ),
    "warmup_ticks": Limit("ticks in which leaders behave like ordinary robots", low=0),
    "leader_speed": Limit("cap of the leaders' scripted motion", "m/s", low=0),
    "leader_trajectory": Limit("leader motion law", choices=tuple(TRAJECTORIES)),
    "leader_params": Limit("keyword arguments of the leader trajectory"),
    "max_time": _positive("the trial ends at the latest here", "s"),
    "max_speed": _positive("speed limit of every robot", "m/s"),
    "max_accel": _positive("speed gained per tick at most", "m/s per tick"),
    "max_brake": _positive("speed lost per tick at most", "m/s per tick"),
    "max_turn_rate": _positive("turn rate limit (r-one-like: one turn per second)", "rad/s"),
    "max_turn_accel": _positive("turn rate gained or lost per tick at most", "rad/s per tick"),
    "turn_gain": _positive("turn rate per rad of heading error, before the limits", "1/s"),
    "drive_angle": _positive("drive only with a heading error below this", "rad", high=math.pi / 2),
    "speed_noise": Limit(
        "applied forward speed scaled by U(1 - x, 1 + x) per tick", low=0, high=1, open_high=True
    ),
    "turn_noise": Limit(
        "applied turn rate scaled by U(1 - x, 1 + x) per tick", low=0, high=1, open_high=True
    ),
    "bearing_noise": Limit("std of the sensed bearing of a neighbour", "rad", low=0),
    "distance_noise": Limit("relative std of the sensed distance of a neighbour", low=0),
    "heading_noise": Limit("std of the sensed relative heading of a neighbour", "rad", low=0),
    "message_loss": Limit(
        "probability that a directed link's message is lost in one tick", low=0, high=1
    ),
    "neighbour_timeout": Limit(
        "ticks a receiver keeps a neighbour whose messages are lost (0: none)", "ticks", low=0
    ),
    "strategy": Limit("controller stage", choices=STRATEGIES),
}

SCHEMA = Schema(
    Scenario,
    LIMITS,
    (
        Relation("leaders", _leaders_within_robots),
        Relation("radio_range", _range_above_bodies),
        Relation("leader_params", _trajectory_accepts_params),
    ),
)
