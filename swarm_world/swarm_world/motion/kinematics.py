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
import functools
import math

import numpy as np
from numba import njit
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

    @functools.cached_property
    def values(self) -> tuple[float, ...]:
        """The limits in field order, as ``_drive`` takes them."""
        return tuple(getattr(self, field.name) for field in dataclasses.fields(self))


def drive(
    speed: FloatArray, turn_rate: FloatArray, desired: FloatArray, limits: DriveLimits
) -> tuple[FloatArray, FloatArray]:
    """Next motor state ``(speed, turn_rate)`` of ``n`` robots, (n,) each, m/s and rad/s.

    speed (n,) current forward speed, m/s (negative = backward); turn_rate (n,) current turn
    rate, rad/s (counter-clockwise positive); desired (n, 2) finite desired motion vectors in
    the body frame (x forward, y left), m/s. Returns ``(speed, turn_rate)``, (n,) each: the
    new forward speed, m/s, and turn rate, rad/s. The bearing and norm of ``desired`` are
    numpy's (its vectorised arctan2 and hypot), the rest is the compiled ``_drive``.
    """
    alpha = np.arctan2(desired[:, 1], desired[:, 0])
    norm = np.hypot(desired[:, 0], desired[:, 1])
    return _drive(
        np.asarray(speed, np.float64),
        np.asarray(turn_rate, np.float64),
        alpha,
        norm,
        *limits.values,
    )


@njit(cache=True)
def _drive(
    speed: FloatArray,
    turn_rate: FloatArray,
    alpha: FloatArray,
    norm: FloatArray,
    max_speed: float,
    max_accel: float,
    max_brake: float,
    max_turn_rate: float,
    max_turn_accel: float,
    turn_gain: float,
    drive_angle: float,
    dt: float,
) -> tuple[FloatArray, FloatArray]:
    """Steps 1-4 of the module docstring for desired vectors at bearings ``alpha`` (n,), rad,
    of norms ``norm`` (n,), m/s."""
    new_speed, new_turn = np.empty_like(speed), np.empty_like(speed)
    turn_limit = 2.0 * max_turn_accel / dt
    for k in range(len(speed)):
        backward = abs(alpha[k]) > np.pi / 2
        error = alpha[k] - math.copysign(np.pi, alpha[k]) if backward else alpha[k]
        target = 0.0
        if abs(error) < drive_angle:
            magnitude = min(norm[k], max_speed)
            target = -magnitude if backward else magnitude
        goal = 0.0 if speed[k] * target < 0.0 else target
        limit = max_accel if abs(goal) > abs(speed[k]) else max_brake
        new_speed[k] = speed[k] + min(max(goal - speed[k], -limit), limit)
        size = abs(error)
        rate = min(min(turn_gain * size, math.sqrt(turn_limit * size)), max_turn_rate)
        step = math.copysign(rate, error) - turn_rate[k]
        new_turn[k] = turn_rate[k] + min(max(step, -max_turn_accel), max_turn_accel)
    return new_speed, new_turn


def wheel_noise(
    rng: np.random.Generator, n: int, speed_noise: float, turn_noise: float
) -> tuple[FloatArray, FloatArray]:
    """(n,) factors ``f_v ~ U(1 - speed_noise, 1 + speed_noise)`` and ``f_w`` likewise."""
    u = rng.random((2, n)) * 2.0 - 1.0
    return 1.0 + speed_noise * u[0], 1.0 + turn_noise * u[1]
