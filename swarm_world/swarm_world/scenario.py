"""Trial configuration: everything one trial needs from the world side, validated.

A ``Scenario`` is a frozen dataclass. Every constructor path (direct, ``from_dict``,
``from_yaml``, ``replace``) runs the same validation and raises ``ConfigError`` naming the
offending key and its allowed values. Defaults follow the authors' simulator (see
/work/shared/notes/reference-simulator-facts.md); the turning limits are our choice for an
r-one-like robot (documented per field).
"""

import dataclasses
import math
import re
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import yaml

from swarm_robot.params import STRATEGIES
from swarm_world.leaders import TRAJECTORIES


class ConfigError(ValueError):
    """A scenario key is unknown, of the wrong type, or out of range."""


@dataclasses.dataclass(frozen=True)
class Scenario:
    """World-side parameters of one trial (units in the comments)."""

    robots: int = 400  # number of robots, including the leaders
    leaders: int = 5  # robots 0..leaders-1 are the leaders
    failure_rate: float = 0.0  # probability that a robot fails within one simulated second
    seed: int = 0  # root of all random streams of the trial
    radio_range: float = 1.2  # m, centre to centre, strictly less
    robot_radius: float = 0.05  # m
    tick_rate: int = 60  # ticks per simulated second, Hz
    arena: float = 0.0  # m, side of the placement square at the origin; 0: the paper's density
    warmup_ticks: int = 100  # ticks in which leaders behave like ordinary robots
    leader_speed: float = 0.25  # m/s, cap of the leaders' scripted motion
    leader_trajectory: str = "radial"  # key of swarm_world.leaders.TRAJECTORIES
    leader_params: Mapping[str, Any] = dataclasses.field(default_factory=dict)  # its kwargs
    max_time: float = 600.0  # s, trial ends at the latest here
    max_speed: float = 1.0  # m/s
    max_accel: float = 0.03  # m/s gained per tick at most
    max_brake: float = 0.3  # m/s lost per tick at most
    max_turn_rate: float = 2.0 * math.pi  # rad/s; one turn per second (our r-one-like choice)
    max_turn_accel: float = 0.2 * math.pi  # rad/s gained or lost per tick (full rate in 10 ticks)
    turn_gain: float = 10.0  # 1/s, turn rate per rad of heading error (before the limits)
    drive_angle: float = 0.1 * math.pi  # rad, drive only with heading error below this
    speed_noise: float = 0.05  # applied forward speed scaled by U(1 - x, 1 + x) per tick
    turn_noise: float = 0.1  # applied turn rate scaled by U(1 - x, 1 + x) per tick
    bearing_noise: float = 0.0  # rad, std of the sensed bearing of a neighbour
    distance_noise: float = 0.0  # relative std of the sensed distance of a neighbour
    heading_noise: float = 0.0  # rad, std of the sensed relative heading of a neighbour
    message_loss: float = 0.0  # probability that a directed link's message is lost in one tick
    neighbour_timeout: int = 3  # ticks a receiver keeps a neighbour whose messages are lost
    strategy: str = "all"  # controller stage, one of STRATEGIES

    @property
    def placement_side(self) -> float:
        """m, side of the placement square: `arena`, or 10 m x sqrt(robots / 400) for 0."""
        return self.arena if self.arena > 0 else 10.0 * math.sqrt(self.robots / 400)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _check_type(f.name, getattr(self, f.name), f.type))
        for key, (test, allowed) in _RANGES.items():
            if not test(self):
                raise ConfigError(f"{key}: {getattr(self, key)!r} not allowed; must be {allowed}")
        _check_trajectory(self)

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "Scenario":
        """Scenario from a mapping; keys not given keep their defaults."""
        if not isinstance(d, Mapping):
            raise ConfigError(f"scenario: expected a mapping of keys, got {type(d).__name__}")
        unknown = sorted(set(d) - _KEYS)
        if unknown:
            raise ConfigError(f"{unknown[0]}: unknown key; allowed keys: {', '.join(_ORDER)}")
        return cls(**d)

    @classmethod
    def from_yaml(cls, path: str | Path) -> "Scenario":
        """Scenario from a YAML file holding one mapping (an empty file gives the defaults)."""
        try:
            text = Path(path).read_text(encoding="utf-8")
            data = yaml.load(text, Loader=_Loader)
        except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
            raise ConfigError(f"scenario file {path}: unreadable ({exc})") from exc
        return cls.from_dict({} if data is None else data)

    def to_dict(self) -> dict[str, Any]:
        """Plain mapping of all keys (YAML-serialisable; from_dict inverts it)."""
        d = dataclasses.asdict(self)
        d["leader_params"] = dict(self.leader_params)
        return d

    def to_yaml(self, path: str | Path) -> None:
        """Write all keys to a YAML file that from_yaml reads back to an equal Scenario."""
        Path(path).write_text(yaml.safe_dump(self.to_dict(), sort_keys=False), encoding="utf-8")

    def replace(self, **changes: Any) -> "Scenario":
        """Copy with some keys changed, validated like from_dict."""
        return Scenario.from_dict({**self.to_dict(), **changes})


class _Loader(yaml.SafeLoader):
    """SafeLoader that also reads exponent floats without a dot (``1e-3``) as floats."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?(?:\d+(?:\.\d*)?|\.\d+)[eE][-+]?\d+$"),
    list("-+0123456789."),
)

_TYPE_NAMES = {int: "an integer", float: "a number", str: "a string"}


def _check_type(key: str, value: Any, annotation: Any) -> Any:
    """Value coerced to the field's type (int -> float allowed; bool never counts as number)."""
    if annotation == Mapping[str, Any]:
        if not isinstance(value, Mapping) or not all(isinstance(k, str) for k in value):
            raise ConfigError(f"{key}: expected a mapping with string keys, got {value!r}")
        return dict(value)
    kind = annotation
    ok = isinstance(value, kind) and not isinstance(value, bool)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if not ok:
        raise ConfigError(
            f"{key}: expected {_TYPE_NAMES[kind]}, got {type(value).__name__} {value!r}"
        )
    return value


def _check_trajectory(s: Scenario) -> None:
    """The leader trajectory factory must accept the scenario's leader_params."""
    try:
        TRAJECTORIES[s.leader_trajectory](s.leaders, s.leader_speed, **s.leader_params)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"leader_params: rejected by {s.leader_trajectory!r}: {exc}") from exc


_RANGES: dict[str, tuple[Callable[[Scenario], bool], str]] = {
    "robots": (lambda s: s.robots >= 1, "an integer >= 1"),
    "leaders": (lambda s: 1 <= s.leaders <= s.robots, "an integer in [1, robots]"),
    "failure_rate": (lambda s: 0.0 <= s.failure_rate <= 1.0, "in [0, 1] (per second)"),
    "seed": (lambda s: s.seed >= 0, "an integer >= 0"),
    "robot_radius": (lambda s: 0.0 < s.robot_radius < math.inf, "finite and > 0"),
    "radio_range": (
        lambda s: 2.0 * s.robot_radius < s.radio_range < math.inf,
        "finite and > 2 * robot_radius",
    ),
    "tick_rate": (lambda s: s.tick_rate >= 1, "an integer >= 1 (Hz)"),
    "arena": (
        lambda s: 0.0 <= s.arena < math.inf,
        "finite and >= 0 (m; 0 = 400 robots per 100 m^2)",
    ),
    "warmup_ticks": (lambda s: s.warmup_ticks >= 0, "an integer >= 0"),
    "leader_speed": (lambda s: 0.0 <= s.leader_speed < math.inf, "finite and >= 0 (m/s)"),
    "leader_trajectory": (
        lambda s: s.leader_trajectory in TRAJECTORIES,
        f"one of {', '.join(TRAJECTORIES)}",
    ),
    "max_time": (lambda s: 0.0 < s.max_time < math.inf, "finite and > 0 (s)"),
    "max_speed": (lambda s: 0.0 < s.max_speed < math.inf, "finite and > 0 (m/s)"),
    "max_accel": (lambda s: 0.0 < s.max_accel < math.inf, "finite and > 0 (m/s per tick)"),
    "max_brake": (lambda s: 0.0 < s.max_brake < math.inf, "finite and > 0 (m/s per tick)"),
    "max_turn_rate": (lambda s: 0.0 < s.max_turn_rate < math.inf, "finite and > 0 (rad/s)"),
    "max_turn_accel": (
        lambda s: 0.0 < s.max_turn_accel < math.inf,
        "finite and > 0 (rad/s per tick)",
    ),
    "turn_gain": (lambda s: 0.0 < s.turn_gain < math.inf, "finite and > 0 (1/s)"),
    "drive_angle": (lambda s: 0.0 < s.drive_angle <= math.pi / 2, "in (0, pi/2] (rad)"),
    "speed_noise": (lambda s: 0.0 <= s.speed_noise < 1.0, "in [0, 1)"),
    "turn_noise": (lambda s: 0.0 <= s.turn_noise < 1.0, "in [0, 1)"),
    "bearing_noise": (lambda s: 0.0 <= s.bearing_noise < math.inf, "finite and >= 0 (rad)"),
    "distance_noise": (lambda s: 0.0 <= s.distance_noise < math.inf, "finite and >= 0"),
    "heading_noise": (lambda s: 0.0 <= s.heading_noise < math.inf, "finite and >= 0 (rad)"),
    "message_loss": (lambda s: 0.0 <= s.message_loss <= 1.0, "in [0, 1]"),
    "neighbour_timeout": (
        lambda s: s.neighbour_timeout >= 0,
        "an integer >= 0 (ticks; 0 = a lost message loses the neighbour)",
    ),
    "strategy": (lambda s: s.strategy in STRATEGIES, f"one of {', '.join(STRATEGIES)}"),
}

_ORDER = tuple(f.name for f in dataclasses.fields(Scenario))
_KEYS = frozenset(_ORDER)
