"""Differential-drive kinematics: turn in place, then drive; speed and acceleration limits."""

import numpy as np

from swarm_world.motion.kinematics import DriveLimits, drive, wheel_noise
from swarm_world.sensing.radio import wrap_angle

LIMITS = DriveLimits(
    max_speed=1.0,
    max_accel=0.03,
    max_brake=0.3,
    max_turn_rate=2 * np.pi,
    max_turn_accel=0.2 * np.pi,
    turn_gain=10.0,
    drive_angle=0.1 * np.pi,
    dt=1 / 60,
)


def simulate(world_desired, ticks, heading=0.0):
    """One robot chasing a fixed world-frame desired vector; returns per-tick history."""
    speed, turn = np.zeros(1), np.zeros(1)
    position = np.zeros(2)
    history = []
    for _ in range(ticks):
        c, s = np.cos(heading), np.sin(heading)
        body = np.array(
            [
                [
                    c * world_desired[0] + s * world_desired[1],
                    -s * world_desired[0] + c * world_desired[1],
                ]
            ]
        )
        error = np.arctan2(body[0, 1], body[0, 0])
        speed, turn = drive(speed, turn, body, LIMITS)
        position = position + speed[0] * LIMITS.dt * np.array([c, s])
        heading = float(wrap_angle(np.array(heading + turn[0] * LIMITS.dt)))
        history.append((error, speed[0], turn[0], position.copy(), heading))
    return history


def test_turns_in_place_before_driving():
    history = simulate((0.0, 0.5), 120)  # desired direction 90 degrees to the left
    turning = [h for h in history if abs(h[0]) >= LIMITS.drive_angle]
    assert len(turning) > 3
    assert all(h[1] == 0.0 and np.all(h[3] == 0.0) for h in turning)
    assert history[0][2] > 0  # turns left, toward the goal
    error, speed, _, position, heading = history[-1]
    assert abs(error) < 1e-3 and abs(heading - np.pi / 2) < 1e-3
    assert speed > 0.45 and position[1] > 0.5 and abs(position[0]) < 0.05


def test_desired_behind_drives_backward_without_turning():
    history = simulate((-0.4, 0.0), 60)
    assert all(h[1] <= 0.0 and h[2] == 0.0 for h in history)
    assert history[-1][3][0] < -0.2


def test_desired_behind_at_an_angle_turns_rear_toward_it_then_reverses():
    history = simulate((-0.5, -0.5 * np.sqrt(3)), 120)  # bearing -120 degrees
    assert history[0][1] == 0.0 and history[0][2] > 0  # rear swings toward it: turn left
    final = history[-1]
    assert final[1] < -0.5
    direction = final[3] / np.hypot(*final[3])
    assert direction @ np.array([-0.5, -0.5 * np.sqrt(3)]) > 0.98


def test_limits_hold_for_random_commands():
    rng = np.random.default_rng(1)
    n = 500
    speed, turn = np.zeros(n), np.zeros(n)
    for _ in range(300):
        desired = rng.normal(0.0, 2.0, (n, 2)) * (rng.random((n, 1)) < 0.7)
        new_speed, new_turn = drive(speed, turn, desired, LIMITS)
        assert np.all(np.abs(new_speed) <= LIMITS.max_speed + 1e-12)
        assert np.all(np.abs(new_speed) - np.abs(speed) <= LIMITS.max_accel + 1e-12)
        assert np.all(np.abs(new_speed - speed) <= LIMITS.max_brake + 1e-12)
        assert np.all(new_speed * speed >= 0.0)  # a reversal passes through zero
        assert np.all(np.abs(new_turn) <= LIMITS.max_turn_rate + 1e-12)
        assert np.all(np.abs(new_turn - turn) <= LIMITS.max_turn_accel + 1e-12)
        speed, turn = new_speed, new_turn


def test_speed_ramps_at_max_accel_to_the_cap():
    speed, turn = np.zeros(1), np.zeros(1)
    speeds = []
    for _ in range(50):
        speed, turn = drive(speed, turn, np.array([[5.0, 0.0]]), LIMITS)
        speeds.append(speed[0])
    np.testing.assert_allclose(np.diff(speeds[:30]), LIMITS.max_accel)
    assert speeds[-1] == LIMITS.max_speed


def test_reversal_brakes_at_max_brake():
    speed, turn = np.array([0.5]), np.zeros(1)
    speed, turn = drive(speed, turn, np.array([[-1.0, 0.0]]), LIMITS)
    assert np.isclose(speed[0], 0.2)
    speed, turn = drive(speed, turn, np.array([[-1.0, 0.0]]), LIMITS)
    assert speed[0] == 0.0
    speed, turn = drive(speed, turn, np.array([[-1.0, 0.0]]), LIMITS)
    assert np.isclose(speed[0], -LIMITS.max_accel)


def test_zero_desired_stops():
    speed, turn = drive(np.array([0.2]), np.array([1.0]), np.zeros((1, 2)), LIMITS)
    assert np.isclose(speed[0], 0.0) and np.isclose(turn[0], 1.0 - LIMITS.max_turn_accel)


def test_wheel_noise_bounds():
    f_speed, f_turn = wheel_noise(np.random.default_rng(0), 10000, 0.05, 0.1)
    assert f_speed.min() >= 0.95 and f_speed.max() <= 1.05
    assert f_turn.min() >= 0.9 and f_turn.max() <= 1.1
    assert abs(f_speed.mean() - 1.0) < 0.002 and abs(f_turn.mean() - 1.0) < 0.004
