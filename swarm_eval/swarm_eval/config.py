"""A trial's configuration: the world's Scenario plus controller parameter overrides.

A YAML trial file holds Scenario keys at the top level and, optionally, a `controller:`
mapping of ControllerParams overrides (weights and thresholds), e.g.

    robots: 400
    leaders: 5
    strategy: all
    failure_rate: 5e-3
    controller:
      weight_tension: 5.0

The keys, types and allowed values come from the two schemas (swarm_world.scenario.SCHEMA,
swarm_robot.params.SCHEMA); the keys both share (radio_range, robot_radius, max_speed,
tick_rate, warmup_ticks) are set at the top level only. This module also holds what the
commands share: their trial arguments, one-line argument errors, and output path checks.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any, NoReturn

from swarm_robot.params import SCHEMA as CONTROLLER_SCHEMA
from swarm_robot.params import STRATEGIES, ControllerParams
from swarm_robot.schema import ConfigError, Key, load_yaml
from swarm_world.scenario import SCHEMA as SCENARIO_SCHEMA
from swarm_world.scenario import Scenario

SHARED = tuple(name for name in CONTROLLER_SCHEMA.keys if name in SCENARIO_SCHEMA)
"""Keys of both the Scenario and ControllerParams: the controller takes the scenario's."""


def controller_params(scenario: Scenario, overrides: Mapping | None = None) -> ControllerParams:
    """The strategy preset of the scenario, sharing its geometry and limits, with overrides."""
    overrides = dict(overrides or {})
    for name in overrides:
        if name in SHARED:
            raise ConfigError(
                f"controller.{name}", "set it at the top level (the world and the robots share it)"
            )
    try:
        params = ControllerParams.preset(
            scenario.strategy, **{name: getattr(scenario, name) for name in SHARED}
        )
        return params.replace(**overrides)
    except ConfigError as error:
        raise error.within("controller") from None


def split_settings(settings: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """KEY=V settings as (Scenario overrides, ControllerParams overrides), checked and typed by
    the schemas: a Scenario key goes to the scenario (the shared ones too, radio_range etc.:
    the controller takes them from it), a controller key to the controller; an unknown key is
    refused (ConfigError)."""
    world = {k: trial_key(k).check(v) for k, v in settings.items() if k in SCENARIO_SCHEMA}
    rules = {k: trial_key(k).check(v) for k, v in settings.items() if k not in SCENARIO_SCHEMA}
    return world, rules


def load_trial(
    path: str | Path | None,
    controller: Mapping[str, object] | None = None,
    **scenario_overrides: object,
) -> tuple[Scenario, ControllerParams]:
    """Scenario and controller parameters from an optional YAML file plus overrides; the
    `controller` overrides apply after the file's `controller:` mapping."""
    data: Any = {}
    if path is not None:
        data = load_yaml(path, "--config")
        data = {} if data is None else data
        if not isinstance(data, dict):
            raise ConfigError(
                "--config", f"{path} must hold a mapping of keys, not a {type(data).__name__}"
            )
    overrides = data.pop("controller", None) or {}
    if not isinstance(overrides, dict):
        raise ConfigError("controller", "must be a mapping of controller keys to values")
    data.update({k: v for k, v in scenario_overrides.items() if v is not None})
    scenario = Scenario.from_dict(data)
    return scenario, controller_params(scenario, {**overrides, **(controller or {})})


def trial_key(name: str) -> Key:
    """The schema key `name` of a trial: a Scenario key or a controller key."""
    for schema in (SCENARIO_SCHEMA, CONTROLLER_SCHEMA):
        if name in schema:
            return schema.keys[name]
    raise ConfigError(name, "unknown key; allowed: Scenario keys and controller keys")


def apply_changes(
    scenario: Scenario, controller: Mapping[str, Any], changes: Mapping[str, Any]
) -> tuple[Scenario, dict[str, Any]]:
    """The scenario and controller overrides with `changes` ({key: value}) applied, as
    `split_settings` routes them; ConfigError if the result is not a valid trial."""
    world, rules = split_settings(changes)
    scenario = scenario.replace(**world)
    controller = {**controller, **rules}
    controller_params(scenario, controller)
    return scenario, controller


# --- the commands' shared arguments -------------------------------------------------------


class ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: 'prog: message (see prog --help)', exit code 2."""

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: {message} (see {self.prog} --help)", file=sys.stderr)
        sys.exit(2)


def add_trial_arguments(ap: argparse.ArgumentParser) -> None:
    """The command-line overrides of a trial's main Scenario keys."""
    ap.add_argument("--strategy", choices=STRATEGIES)
    ap.add_argument("--robots", type=int)
    ap.add_argument("--leaders", type=int)
    ap.add_argument("--failure-rate", type=float, help="probability per robot per simulated s")
    ap.add_argument("--seed", type=int)
    ap.add_argument("--max-time", type=float, help="simulated s")


def trial_overrides(args: argparse.Namespace) -> dict[str, object]:
    """The Scenario keys given on the command line (see add_trial_arguments)."""
    keys = ("strategy", "robots", "leaders", "failure_rate", "seed", "max_time")
    return {k: getattr(args, k) for k in keys if getattr(args, k) is not None}


def output_file(key: str, path: str | Path) -> Path:
    """`path` if a file can be written there (its missing parent folders are allowed), else
    ConfigError naming `key`."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(key, f"{path} is a directory; must be a file path")
    if path.exists():
        if not os.access(path, os.W_OK):
            raise ConfigError(key, f"{path} is not writable")
        return path
    _check_parent(key, path)
    return path


def output_dir(key: str, path: str | Path) -> Path:
    """`path` if a directory can be made or written there, else ConfigError naming `key`."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(key, f"{path} is a file; must be a directory")
    if path.is_dir():
        if not os.access(path, os.W_OK | os.X_OK):
            raise ConfigError(key, f"{path} is not writable")
        return path
    _check_parent(key, path)
    return path


def _check_parent(key: str, path: Path) -> None:
    """The nearest existing folder above `path` must be a writable directory."""
    parent = path.absolute().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError(key, f"{path} is under {parent}, which is a file")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError(key, f"{path}: the directory {parent} is not writable")
