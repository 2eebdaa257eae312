"""Scenario validation: every bad value raises ConfigError naming the key."""

import math

import pytest

from swarm_world.scenario import MAX_ROBOTS, STRATEGIES, ConfigError, Scenario

BAD_VALUES = [
    ("robots", 0),
    ("robots", MAX_ROBOTS + 1),
    ("seed", 2**63),
    ("max_time", math.nan),
    ("leader_speed", math.inf),
    ("leader_params", {1: 2}),
    ("robots", 4.5),
    ("robots", "400"),
    ("robots", True),
    ("leaders", 0),
    ("leaders", 401),
    ("failure_rate", -0.1),
    ("failure_rate", 1.5),
    ("failure_rate", math.nan),
    ("failure_rate", "often"),
    ("seed", -1),
    ("radio_range", -1.2),
    ("radio_range", 0.05),
    ("radio_range", math.inf),
    ("robot_radius", 0.0),
    ("tick_rate", 0),
    ("tick_rate", 60.5),
    ("arena", -10.0),
    ("warmup_ticks", -1),
    ("leader_speed", -0.25),
    ("leader_trajectory", "zigzag"),
    ("leader_params", [1, 2]),
    ("max_time", 0.0),
    ("max_speed", 0.0),
    ("max_accel", -0.03),
    ("max_brake", 0.0),
    ("max_turn_rate", 0.0),
    ("max_turn_accel", 0.0),
    ("turn_gain", -1.0),
    ("drive_angle", 0.0),
    ("drive_angle", 2.0),
    ("speed_noise", 1.0),
    ("turn_noise", -0.1),
    ("bearing_noise", -0.01),
    ("distance_noise", math.nan),
    ("heading_noise", -1.0),
    ("message_loss", 1.01),
    ("neighbour_timeout", -1),
    ("neighbour_timeout", 2.5),
    ("strategy", "fancy"),
    ("strategy", 3),
]


def test_defaults_are_the_authors_setup():
    s = Scenario()
    assert (s.robots, s.leaders, s.radio_range, s.robot_radius, s.tick_rate) == (
        400,
        5,
        1.2,
        0.05,
        60,
    )
    assert (s.warmup_ticks, s.leader_speed, s.placement_side, s.strategy) == (
        100,
        0.25,
        10.0,
        "all",
    )
    assert Scenario.from_dict({}) == s


@pytest.mark.parametrize("key,value", BAD_VALUES)
def test_bad_value_names_the_key(key, value):
    with pytest.raises(ConfigError, match=key):
        Scenario.from_dict({key: value})
    with pytest.raises(ConfigError, match=key):
        Scenario().replace(**{key: value})


def test_message_lists_allowed_values():
    with pytest.raises(ConfigError) as err:
        Scenario.from_dict({"strategy": "fancy"})
    assert all(name in str(err.value) for name in STRATEGIES)
    with pytest.raises(ConfigError, match=r"\[0, 1\] \(1/s\)"):
        Scenario.from_dict({"failure_rate": 2.0})
    with pytest.raises(
        ConfigError, match=r"^seed: \d+ not allowed; must be an integer >= 0 and < 2\^63$"
    ):
        Scenario.from_dict({"seed": 2**70})


def test_unknown_key_is_rejected():
    with pytest.raises(ConfigError, match="robot: unknown key"):
        Scenario.from_dict({"robot": 10})


def test_not_a_mapping_is_rejected():
    with pytest.raises(ConfigError, match="mapping"):
        Scenario.from_dict([("robots", 10)])


def test_int_for_float_is_accepted_and_converted():
    s = Scenario.from_dict({"failure_rate": 0, "arena": 20})
    assert isinstance(s.failure_rate, float) and isinstance(s.arena, float)


def test_replace_validates_and_keeps_other_keys():
    s = Scenario(robots=100, seed=3).replace(failure_rate=0.006)
    assert (s.robots, s.seed, s.failure_rate) == (100, 3, 0.006)
    with pytest.raises(ConfigError, match="bogus"):
        s.replace(bogus=1)


def test_leader_params_are_checked_by_the_trajectory():
    ok = Scenario(
        leaders=2, leader_trajectory="fixed_directions", leader_params={"angles": [0.0, 1.0]}
    )
    assert ok.leader_params == {"angles": [0.0, 1.0]}
    with pytest.raises(ConfigError, match="leader_params"):
        ok.replace(leader_params={"angles": [0.0]})
    with pytest.raises(ConfigError, match="leader_params"):
        Scenario(leader_params={"angles": [0.0]})  # radial takes no parameters


def test_yaml_round_trip(tmp_path):
    s = Scenario(
        robots=50,
        leaders=2,
        failure_rate=0.008,
        seed=7,
        strategy="leader",
        leader_trajectory="fixed_directions",
        leader_params={"angles": [0.5, -2.0]},
    )
    path = tmp_path / "trial.yaml"
    s.to_yaml(path)
    assert Scenario.from_yaml(path) == s


def test_yaml_reads_exponent_floats_and_empty_file(tmp_path):
    path = tmp_path / "trial.yaml"
    path.write_text("failure_rate: 6e-3\nmessage_loss: 1E-1\n")
    s = Scenario.from_yaml(path)
    assert (s.failure_rate, s.message_loss) == (0.006, 0.1)
    path.write_text("")
    assert Scenario.from_yaml(path) == Scenario()


@pytest.mark.parametrize("text", ["robots: [1, 2\n", "- 1\n- 2\n", "robots: 10\nrobots: x: y\n"])
def test_unreadable_or_malformed_yaml(tmp_path, text):
    path = tmp_path / "trial.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError):
        Scenario.from_yaml(path)


def test_missing_yaml_file(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        Scenario.from_yaml(tmp_path / "nope.yaml")
