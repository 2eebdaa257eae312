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
    return _drive(
        np.asarray(speed, np.float64),
        np.asarray(turn_rate, np.float64),
        *_polar(desired),
        *limits.values,
    )


def actuate(
    motor: tuple[FloatArray, FloatArray],
    ids: NDArray[np.int64],
    desired: FloatArray,
    factors: tuple[FloatArray, FloatArray],
    headings: FloatArray,
    fixed: FloatArray,
    limits: DriveLimits,
) -> tuple[FloatArray, FloatArray]:
    """The motion applied in one tick: world-frame velocities (m, 2), m/s, and turn rates
    (m,), rad/s, of the m robots ``ids`` (ascending global ids) at ``headings`` (m,), rad.

    The motor state ``motor = (speed, turn_rate)``, (robots,) each by global id, steps under
    the desired vectors (m, 2) as in ``drive`` and is updated in place; the applied motion is
    ``(v f_v (cos h, sin h), w f_w)`` with ``factors = (f_v, f_w)`` (robots,) from
    ``wheel_noise``. The first ``len(fixed)`` rows instead move at ``fixed`` (k, 2) without
    turning, and their motor state is left as it is (the scripted leaders).
    """
    return _actuate(
        *motor,
        ids,
        *_polar(desired),
        *factors,
        np.cos(headings),
        np.sin(headings),
        fixed,
        *limits.values,
    )


def _polar(desired: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Bearings (n,), rad, and norms (n,) of the vectors ``desired`` (n, 2), by numpy."""
    return np.arctan2(desired[:, 1], desired[:, 0]), np.hypot(desired[:, 0], desired[:, 1])


@njit(cache=True, error_model="numpy")
def _motor(
    speed: float,
    turn_rate: float,
    alpha: float,
    norm: float,
    max_speed: float,
    max_accel: float,
    max_brake: float,
    max_turn_rate: float,
    max_turn_accel: float,
    turn_gain: float,
    drive_angle: float,
    dt: float,
) -> tuple[float, float]:
    """Steps 1-4 of the module docstring for one robot with the desired vector at bearing
    ``alpha``, rad, of norm ``norm``, m/s: the new ``(speed, turn_rate)``."""
    backward = abs(alpha) > np.pi / 2
    error = alpha - math.copysign(np.pi, alpha) if backward else alpha
    target = 0.0
    if abs(error) < drive_angle:
        magnitude = min(norm, max_speed)
        target = -magnitude if backward else magnitude
    goal = 0.0 if speed * target < 0.0 else target
    limit = max_accel if abs(goal) > abs(speed) else max_brake
    new_speed = speed + min(max(goal - speed, -limit), limit)
    size = abs(error)
    rate = min(min(turn_gain * size, math.sqrt(2.0 * max_turn_accel / dt * size)), max_turn_rate)
    step = math.copysign(rate, error) - turn_rate
    return new_speed, turn_rate + min(max(step, -max_turn_accel), max_turn_accel)


@njit(cache=True, error_model="numpy")
def _drive(
    speed: FloatArray,
    turn_rate: FloatArray,
    alpha: FloatArray,
    norm: FloatArray,
    *limits: float,
) -> tuple[FloatArray, FloatArray]:
    """``_motor`` of every robot: the new ``(speed, turn_rate)``, (n,) each."""
    new_speed, new_turn = np.empty_like(speed), np.empty_like(speed)
    for k in range(len(speed)):
        new_speed[k], new_turn[k] = _motor(speed[k], turn_rate[k], alpha[k], norm[k], *limits)
    return new_speed, new_turn


@njit(cache=True, error_model="numpy")
def _actuate(
    speed: FloatArray,
    turn_rate: FloatArray,
    ids: NDArray[np.int64],
    alpha: FloatArray,
    norm: FloatArray,
    f_speed: FloatArray,
    f_turn: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    fixed: FloatArray,
    *limits: float,
) -> tuple[FloatArray, FloatArray]:
    """``actuate`` after numpy's bearings, norms, cosines and sines."""
    velocity, omega = np.empty((len(ids), 2)), np.empty(len(ids))
    for k in range(len(ids)):
        if k < len(fixed):
            velocity[k, 0], velocity[k, 1], omega[k] = fixed[k, 0], fixed[k, 1], 0.0
            continue
        i = ids[k]
        v, w = _motor(speed[i], turn_rate[i], alpha[k], norm[k], *limits)
        speed[i], turn_rate[i] = v, w
        applied = v * f_speed[i]
        velocity[k, 0], velocity[k, 1] = applied * cos[k], applied * sin[k]
        omega[k] = w * f_turn[i]
    return velocity, omega


def wheel_noise(
    rng: np.random.Generator, n: int, speed_noise: float, turn_noise: float
) -> tuple[FloatArray, FloatArray]:
    """(n,) factors ``f_v ~ U(1 - speed_noise, 1 + speed_noise)`` and ``f_w`` likewise."""
    return _factors(rng.random((2, n)), speed_noise, turn_noise)


@njit(cache=True, error_model="numpy")
def _factors(u: FloatArray, speed_noise: float, turn_noise: float) -> tuple[FloatArray, FloatArray]:
    """``wheel_noise`` from the uniform draws ``u`` (2, n) in [0, 1)."""
    f_speed, f_turn = np.empty(u.shape[1]), np.empty(u.shape[1])
    for k in range(u.shape[1]):
        f_speed[k] = 1.0 + speed_noise * (u[0, k] * 2.0 - 1.0)
        f_turn[k] = 1.0 + turn_noise * (u[1, k] * 2.0 - 1.0)
    return f_speed, f_turn
