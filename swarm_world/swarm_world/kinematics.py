"""Differential-drive (r-one) kinematics: desired motion vector -> forward speed, turn rate.

Per tick, for every robot (vectorised), with desired vector ``d`` (body frame, m/s) at
bearing ``alpha = atan2(d_y, d_x)``:

1. Face: the front if ``|alpha| <= pi/2``, else the rear (the robot may drive backward);
   heading error ``e = alpha`` or ``wrap(alpha - pi)``, so ``|e| <= pi/2``.
2. Target speed ``v* = +-min(|d|, max_speed)`` (sign of the faced side) if
   ``|e| < drive_angle``, else ``v* = 0`` (turn in place, braking).
3. Target turn rate ``w* = sign(e) min(turn_gain |e|, sqrt(2 A |e|), max_turn_rate)``, with
   ``A = max_turn_accel / dt`` (rad/s^2): proportional, but never faster than a rate from
   which the turn can still stop at ``e = 0`` under the turn-acceleration limit.
4. Ramps: ``v`` moves toward ``v*`` by at most ``max_accel`` per tick when speeding up and
   ``max_brake`` per tick when slowing down; a sign reversal first brakes to 0. ``w``
   moves toward ``w*`` by at most ``max_turn_accel`` per tick.

The returned ``(v, w)`` is the motor state (noiseless). The motion applied in the tick is
``(v f_v, w f_w)`` with per-robot factors from ``wheel_noise`` (the authors' 1 +- 0.05 on
speed and 1 +- 0.1 on rotation, uniform); the world turns it into a world-frame velocity
``v f_v (cos h, sin h)`` at heading ``h``.
"""

import dataclasses

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclasses.dataclass(frozen=True)
class DriveLimits:
    """Actuation limits (see scenario.Scenario for defaults)."""

    max_speed: float  # m/s
    max_accel: float  # m/s per tick
    max_brake: float  # m/s per tick
    max_turn_rate: float  # rad/s
    max_turn_accel: float  # rad/s per tick
    turn_gain: float  # 1/s
    drive_angle: float  # rad
    dt: float  # s per tick


def drive(
    speed: FloatArray, turn_rate: FloatArray, desired: FloatArray, limits: DriveLimits
) -> tuple[FloatArray, FloatArray]:
    """Next motor state ``(speed, turn_rate)`` of ``n`` robots, (n,) each, m/s and rad/s.

    speed (n,) is the current forward speed, m/s (negative = backward); turn_rate (n,) the
    current turn rate, rad/s (counter-clockwise positive); desired (n, 2) the desired motion
    vectors in the body frame (x forward, y left), m/s; limits the actuation limits.
    """
    alpha = np.arctan2(desired[:, 1], desired[:, 0])
    backward = np.abs(alpha) > np.pi / 2
    error = np.where(backward, alpha - np.copysign(np.pi, alpha), alpha)
    magnitude = np.minimum(np.hypot(desired[:, 0], desired[:, 1]), limits.max_speed)
    aligned = np.abs(error) < limits.drive_angle
    target_speed = np.where(aligned, np.where(backward, -magnitude, magnitude), 0.0)
    new_speed = _ramp_speed(speed, target_speed, limits.max_accel, limits.max_brake)
    step = limits.max_turn_accel
    new_turn = turn_rate + np.clip(_turn_target(error, limits) - turn_rate, -step, step)
    return new_speed, new_turn


def _turn_target(error: FloatArray, limits: DriveLimits) -> FloatArray:
    """(n,) target turn rate, rad/s, for heading errors ``error`` (n,), rad (step 3)."""
    size = np.abs(error)
    stoppable = np.sqrt(2.0 * limits.max_turn_accel / limits.dt * size)
    rate = np.minimum(np.minimum(limits.turn_gain * size, stoppable), limits.max_turn_rate)
    return np.copysign(rate, error)


def _ramp_speed(
    speed: FloatArray, target: FloatArray, max_accel: float, max_brake: float
) -> FloatArray:
    """(n,) speed moved toward ``target`` (n,) under the acceleration/braking limits (step 4)."""
    goal = np.where(speed * target < 0.0, 0.0, target)
    limit = np.where(np.abs(goal) > np.abs(speed), max_accel, max_brake)
    return speed + np.clip(goal - speed, -limit, limit)


def wheel_noise(
    rng: np.random.Generator, n: int, speed_noise: float, turn_noise: float
) -> tuple[FloatArray, FloatArray]:
    """(n,) factors ``f_v ~ U(1 - speed_noise, 1 + speed_noise)`` and ``f_w`` likewise."""
    u = rng.random((2, n)) * 2.0 - 1.0
    return 1.0 + speed_noise * u[0], 1.0 + turn_noise * u[1]
