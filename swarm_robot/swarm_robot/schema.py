"""Configuration schemas: the keys, types, units and allowed values of a configured thing.

A configured thing (Scenario, ControllerParams, a node's own options) is a frozen dataclass
of typed defaults. Its ``Schema`` is derived from the dataclass fields (name, type, default)
plus a table of ``Limit`` (description, unit, allowed range or choices, whether it may
change during a run) and a few ``Relation`` checks between keys. A field without a table
entry is still a key: any finite number, any integer, any string. Everything that reads
configuration (YAML files, ROS 2 parameters, ``swarm-launch --set``) goes through
``Schema.check``/``Schema.build``, so the messages are the same everywhere: one line,
``key: value not allowed; must be <what is allowed>``, in a ``ConfigError``.

``load_yaml`` is the one YAML reader, with YAML 1.2 core-schema scalars: ``5e-3`` is a
float, ``on``/``yes`` are strings, ``.nan``/``.inf`` are floats (and then refused).
"""

from __future__ import annotations

import dataclasses
import math
import re
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import yaml

INT64 = (-(2**63), 2**63 - 1)
"""The range of a ROS 2 integer parameter, and so of every integer key."""


class ConfigError(ValueError):
    """Bad configuration: `key` names what is wrong, `problem` says what is allowed."""

    def __init__(self, key: str, problem: str) -> None:
        super().__init__(f"{key}: {problem}")
        self.key, self.problem = key, problem

    def within(self, section: str) -> ConfigError:
        """The same error for a key inside `section` (e.g. controller.weight_tension)."""
        return ConfigError(f"{section}.{self.key}", self.problem)


@dataclasses.dataclass(frozen=True)
class Limit:
    """What one key means and allows: `low`/`high` bound numbers (inclusive unless
    `open_low`/`open_high`), `choices` lists the allowed strings; `runtime` keys may change
    during a run (a writable ROS parameter), all others are fixed once a run starts."""

    doc: str = ""
    unit: str = ""
    low: float | None = None
    high: float | None = None
    open_low: bool = False
    open_high: bool = False
    choices: tuple[str, ...] = ()
    runtime: bool = False


@dataclasses.dataclass(frozen=True)
class Relation:
    """A check between keys: `problem(instance)` is None or what `key` must be instead."""

    key: str
    problem: Callable[[Any], str | None]


_KIND_NAMES = {
    bool: "true or false",
    int: "an integer",
    float: "a finite number",
    str: "a string",
    dict: "a mapping of names to values",
    list: "a list of strings",
}


@dataclasses.dataclass(frozen=True)
class Key:
    """One configuration key: its name, Python type (bool, int, float, str, dict or list of
    str), default and limit."""

    name: str
    kind: type
    default: Any
    limit: Limit

    def allowed(self) -> str:
        """What the key allows, in words, e.g. 'a finite number in [0, 1] (1/s)'."""
        lim = self.limit
        if lim.choices:
            text = f"one of {', '.join(lim.choices)}"
        else:
            text = _KIND_NAMES[self.kind]
            low, high = self.bounds()
            if self.kind in (int, float) and (lim.low is not None or lim.high is not None):
                text += " " + _range_text(low, high, lim)
        return f"{text} ({lim.unit})" if lim.unit else text

    def bounds(self) -> tuple[float, float]:
        """Inclusive-or-open numeric bounds, integers within INT64."""
        lim = self.limit
        if self.kind is int:
            low = INT64[0] if lim.low is None else max(INT64[0], int(lim.low))
            high = INT64[1] if lim.high is None else min(INT64[1], int(lim.high))
            return low, high
        return (
            -math.inf if lim.low is None else lim.low,
            math.inf if lim.high is None else lim.high,
        )

    def check(self, value: Any) -> Any:
        """The value, of the key's type (an integer is taken for a float), or ConfigError."""
        if not self._type_ok(value):
            raise self.refuse(value)
        if self.kind is float:
            value = float(value)
        if self.kind is dict:
            return dict(value)
        if self.kind is list:
            return list(value)
        if self.kind in (int, float) and not self._in_range(value):
            raise self.refuse(value)
        if self.limit.choices and value not in self.limit.choices:
            raise self.refuse(value)
        return value

    def parse(self, text: str) -> Any:
        """The value of a command-line `text`: a string key takes the text as it is, any
        other key reads it as a YAML value."""
        return self.check(text if self.kind is str else load_yaml_text(text, self.name))

    def refuse(self, value: Any) -> ConfigError:
        return ConfigError(self.name, f"{value!r} not allowed; must be {self.allowed()}")

    def _type_ok(self, value: Any) -> bool:
        if self.kind is bool:
            return isinstance(value, bool)
        if isinstance(value, bool):
            return False
        if self.kind is float:
            return isinstance(value, int | float) and math.isfinite(value)
        if self.kind is dict:
            return isinstance(value, Mapping) and all(isinstance(k, str) for k in value)
        if self.kind is list:
            return isinstance(value, list | tuple) and all(isinstance(v, str) for v in value)
        return isinstance(value, self.kind)

    def _in_range(self, value: float) -> bool:
        low, high = self.bounds()
        lim = self.limit
        above = value > low if lim.open_low else value >= low
        below = value < high if lim.open_high else value <= high
        return above and below


def _range_text(low: float, high: float, lim: Limit) -> str:
    if lim.high is None:
        ros = " and < 2^63" if high == INT64[1] else ""
        return f"{'>' if lim.open_low else '>='} {low:g}{ros}"
    if lim.low is None:
        return f"{'<' if lim.open_high else '<='} {high:g}"
    return f"in {'(' if lim.open_low else '['}{low:g}, {high:g}{')' if lim.open_high else ']'}"


class Schema:
    """The keys of the dataclass `cls`, from its fields and the `limits` table."""

    def __init__(
        self,
        cls: type,
        limits: Mapping[str, Limit] | None = None,
        relations: Iterable[Relation] = (),
    ) -> None:
        limits = dict(limits or {})
        self.cls = cls
        self.keys: dict[str, Key] = {}
        for f in dataclasses.fields(cls):
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            self.keys[f.name] = Key(f.name, type(default), default, limits.pop(f.name, Limit()))
        if limits:
            raise TypeError(f"limits for keys that {cls.__name__} lacks: {sorted(limits)}")
        self.relations = tuple(relations)

    def __contains__(self, name: str) -> bool:
        return name in self.keys

    def validate(self, instance: Any) -> None:
        """For __post_init__: check and coerce every field of `instance`, then the relations."""
        for key in self.keys.values():
            object.__setattr__(instance, key.name, key.check(getattr(instance, key.name)))
        for relation in self.relations:
            problem = relation.problem(instance)
            if problem is not None:
                value = getattr(instance, relation.key)
                raise ConfigError(relation.key, f"{value!r} not allowed; must be {problem}")

    def build(self, values: Any, base: Any = None) -> Any:
        """An instance from a mapping of keys (unknown keys refused), the others from `base`
        (default: the dataclass defaults)."""
        if not isinstance(values, Mapping):
            raise ConfigError(
                self.cls.__name__, f"expected a mapping of keys, got {type(values).__name__}"
            )
        self.refuse_unknown(values)
        if base is None:
            return self.cls(**values)
        return dataclasses.replace(base, **values)

    def refuse_unknown(self, names: Iterable[str]) -> None:
        unknown = sorted(set(names) - set(self.keys), key=str)
        if unknown:
            raise ConfigError(str(unknown[0]), f"unknown key; allowed keys: {', '.join(self.keys)}")


# --- YAML ---------------------------------------------------------------------------------


class _Yaml12Loader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema's booleans, integers and floats."""


_Yaml12Loader.yaml_implicit_resolvers = {
    first: [
        (tag, rx) for tag, rx in resolvers if tag.rsplit(":", 1)[-1] not in ("bool", "int", "float")
    ]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
for _tag, _pattern, _first in (
    ("bool", r"true|True|TRUE|false|False|FALSE", "tTfF"),
    ("int", r"[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+", "-+0123456789"),
    (
        "float",
        r"[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN)",
        "-+0123456789.",
    ),
):
    _Yaml12Loader.add_implicit_resolver(
        f"tag:yaml.org,2002:{_tag}", re.compile(f"^(?:{_pattern})$"), list(_first)
    )


def _construct_int(loader: yaml.SafeLoader, node: yaml.ScalarNode) -> int:
    text = loader.construct_scalar(node)
    return int(text, 0) if text[:2] in ("0o", "0x") else int(text)


_Yaml12Loader.add_constructor("tag:yaml.org,2002:int", _construct_int)


def load_yaml_text(text: str, what: str, source: str = "") -> Any:
    """The value of YAML `text` (from `source`, for the message); ConfigError naming `what`
    if it is not valid YAML."""
    try:
        return yaml.load(text, Loader=_Yaml12Loader)
    except yaml.YAMLError as error:
        raise ConfigError(what, f"{source}not valid YAML ({_one_line(error)})") from error


def load_yaml(path: str | Path, what: str) -> Any:
    """The content of the UTF-8 YAML file `path` (None if empty); ConfigError naming `what`
    if it cannot be read."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except UnicodeDecodeError as error:
        raise ConfigError(what, f"{path} is not UTF-8 text ({error.reason})") from error
    except OSError as error:
        raise ConfigError(what, f"cannot read {path} ({error.strerror or error})") from error
    return load_yaml_text(text, what, source=f"{path} is ")


class _QuotingDumper(yaml.SafeDumper):
    """SafeDumper that also quotes strings YAML 1.2 reads as numbers (e.g. '5e-3'), so that
    both load_yaml and ROS 2 (YAML 1.1 booleans) read every string back as a string."""


for _first, _resolvers in _Yaml12Loader.yaml_implicit_resolvers.items():
    for _tag, _rx in _resolvers:
        _QuotingDumper.add_implicit_resolver(_tag, _rx, [_first])


def dump_yaml(data: Any, flow: bool = False) -> str:
    """YAML text that load_yaml and ROS 2 read back to `data` (on one line if `flow`)."""
    return yaml.dump(data, Dumper=_QuotingDumper, sort_keys=False, default_flow_style=flow)


def _one_line(error: yaml.YAMLError) -> str:
    mark = getattr(error, "problem_mark", None)
    problem = getattr(error, "problem", None) or str(error)
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
    return " ".join(f"{problem}{where}".split())
