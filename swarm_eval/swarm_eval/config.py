"""A trial's configuration: the world's Scenario plus controller parameter overrides.

A YAML trial file holds Scenario keys at the top level and, optionally, a `controller:`
mapping of ControllerParams overrides (weights and thresholds), e.g.

    robots: 400
    leaders: 5
    strategy: all
    failure_rate: 0.002
    controller:
      weight_tension: 5.0
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import fields
from pathlib import Path

import yaml

from swarm_robot.params import STRATEGIES, ControllerParams, ParameterError
from swarm_world.scenario import ConfigError, Scenario

SCENARIO_KEYS = frozenset(f.name for f in fields(Scenario))
CONTROLLER_KEYS = frozenset(f.name for f in fields(ControllerParams))


def controller_params(scenario: Scenario, overrides: dict | None = None) -> ControllerParams:
    """The strategy preset of the scenario, sharing its geometry and limits, with overrides."""
    try:
        params = ControllerParams.preset(
            scenario.strategy,
            radio_range=scenario.radio_range,
            robot_radius=scenario.robot_radius,
            max_speed=scenario.max_speed,
            warmup_ticks=scenario.warmup_ticks,
            tick_rate=scenario.tick_rate,
        )
        return params.replace(**(overrides or {}))
    except (ParameterError, TypeError) as error:
        raise ConfigError(f"controller: {error}") from error


def split_settings(settings: Mapping[str, object]) -> tuple[dict, dict]:
    """KEY=V settings as (Scenario overrides, ControllerParams overrides).

    A key goes to the dataclass that has it, to both when both do (radio_range, robot_radius,
    max_speed, tick_rate, warmup_ticks), as `swarm-launch --set` gives it to every node.
    """
    unknown = sorted(set(settings) - SCENARIO_KEYS - CONTROLLER_KEYS)
    if unknown:
        raise ConfigError(
            f"{unknown[0]}: unknown key; allowed: scenario keys "
            f"({', '.join(sorted(SCENARIO_KEYS))}) and controller keys "
            f"({', '.join(sorted(CONTROLLER_KEYS))})"
        )
    scenario = {k: v for k, v in settings.items() if k in SCENARIO_KEYS}
    return scenario, {k: v for k, v in settings.items() if k in CONTROLLER_KEYS}


def load_trial(
    path: str | Path | None,
    controller: Mapping[str, object] | None = None,
    **scenario_overrides: object,
) -> tuple[Scenario, ControllerParams]:
    """Scenario and controller parameters from an optional YAML file plus overrides; the
    `controller` overrides apply after the file's `controller:` mapping."""
    data: dict = {}
    if path is not None:
        try:
            data = yaml.safe_load(Path(path).read_text()) or {}
        except (OSError, yaml.YAMLError) as error:
            raise ConfigError(f"cannot read trial config {path}: {error}") from error
        if not isinstance(data, dict):
            raise ConfigError(f"trial config {path} must be a mapping of keys to values")
    overrides = data.pop("controller", None) or {}
    if not isinstance(overrides, dict):
        raise ConfigError("controller: must be a mapping of parameter names to values")
    data.update({k: v for k, v in scenario_overrides.items() if v is not None})
    scenario = Scenario.from_dict(data)
    return scenario, controller_params(scenario, {**overrides, **(controller or {})})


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
