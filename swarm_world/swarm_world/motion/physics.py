"""Rigid-disc contact physics (pymunk / Chipmunk2D), the stand-in for the authors' JBox2D.

Robots are dynamic discs (radius ``robot_radius``, mass 0.1 kg, moment of a uniform disc)
in a plane without gravity, walls or damping (``Space.damping = 1``).

Drive model: ``set_velocities`` makes every body's velocity equal the commanded one at the
start of the next velocity solve; the contact solver then corrects it. This is done with a
one-step force ``f = m (v_cmd - v) / dt`` and torque ``tau = I (w_cmd - w) / dt``, because
Chipmunk's step integrates positions *before* velocities (semi-implicit Euler): writing the
velocity directly would let positions move with the uncorrected command and robots would
push through each other. Consequence: a command moves the positions from the following
step on (one tick of actuator delay); ``state`` reports the corrected velocity that the
next step will use.

Contact parameters: the pair values are friction 0.9 and restitution 0.5, as JBox2D
computed them for two identical robots (friction sqrt(f_a f_b), restitution max). Chipmunk
multiplies the two shapes' values, so each shape gets sqrt(0.9) and sqrt(0.5). The
allowed overlap ``collision_slop`` is 1 mm (Chipmunk's default of 0.1 suits pixels, not m);
overlap beyond it is pushed apart at 30 % per 1/60 s step (``collision_bias``; Chipmunk's
default of 10 % let crowds pushing inward sink ~5 mm into each other). As in any
discrete-time solver, discs meeting at relative speed ``u`` overlap by up to ``u dt`` in
the step in which the contact appears.

Bulk access uses ``pymunk.batch`` (records in Chipmunk's native body order); the order is
re-read after every removal and mapped to our order (creation order of the live bodies) by
two compiled kernels, one packing the drive records and one unpacking the state; the drive
records live in one buffer that pymunk reads in place, replaced only after a removal.
"""

import math

import numpy as np
import pymunk
import pymunk.batch as batch
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

MASS = 0.1  # kg
PAIR_FRICTION = 0.9
PAIR_RESTITUTION = 0.5
COLLISION_SLOP = 1e-3  # m
OVERLAP_FIX_PER_60HZ_STEP = 0.3  # fraction of the overlap removed per 1/60 s

_STATE = (
    batch.BodyFields.ANGLE
    | batch.BodyFields.POSITION
    | batch.BodyFields.VELOCITY
    | batch.BodyFields.ANGULAR_VELOCITY
)
_DRIVE = batch.BodyFields.FORCE | batch.BodyFields.TORQUE
_STATE_LAYOUT, _DRIVE_LAYOUT = batch.get_body_layout(_STATE), batch.get_body_layout(_DRIVE)
_STATE_STRIDE, _DRIVE_STRIDE = _STATE_LAYOUT.float_stride, _DRIVE_LAYOUT.float_stride
_STATE_OFFSETS = tuple(
    _STATE_LAYOUT[field][0]
    for field in (
        batch.BodyFields.POSITION,
        batch.BodyFields.ANGLE,
        batch.BodyFields.VELOCITY,
        batch.BodyFields.ANGULAR_VELOCITY,
    )
)
_DRIVE_OFFSETS = (
    _DRIVE_LAYOUT[batch.BodyFields.FORCE][0],
    _DRIVE_LAYOUT[batch.BodyFields.TORQUE][0],
)


class DiscPhysics:
    """Contact physics of ``n`` discs; arrays are indexed by live body, in creation order."""

    def __init__(self, positions: FloatArray, headings: FloatArray, radius: float) -> None:
        """Discs at ``positions`` (n, 2), m, with ``headings`` (n,), rad, at rest."""
        self.space = pymunk.Space()
        self.space.damping = 1.0
        self.space.collision_slop = COLLISION_SLOP
        self.space.collision_bias = (1.0 - OVERLAP_FIX_PER_60HZ_STEP) ** 60
        moment = pymunk.moment_for_circle(MASS, 0.0, radius)
        self.moment = moment
        self.bodies: list[pymunk.Body] = []
        for (x, y), angle in zip(
            np.asarray(positions, float), np.asarray(headings, float), strict=True
        ):
            body = pymunk.Body(MASS, moment)
            body.position = (float(x), float(y))
            body.angle = float(angle)
            shape = pymunk.Circle(body, radius)
            shape.friction = math.sqrt(PAIR_FRICTION)
            shape.elasticity = math.sqrt(PAIR_RESTITUTION)
            self.space.add(body, shape)
            self.bodies.append(body)
        self._buffer = batch.Buffer()
        self._drive = batch.Buffer()
        self._command_v = np.zeros((len(self.bodies), 2))
        self._command_w = np.zeros(len(self.bodies))
        self._reorder()

    def __len__(self) -> int:
        return len(self.bodies)

    def _reorder(self) -> None:
        """After a change of the live bodies: map Chipmunk's order to ours, give pymunk a new
        drive record buffer and read the state."""
        self._native = self._native_order()
        self._records = np.zeros((len(self.bodies), _DRIVE_STRIDE))
        self._drive.set_float_buf(self._records.reshape(-1))
        self._state = self._read_state()

    def _native_order(self) -> IntArray:
        """(n,) our index of each body, in Chipmunk's iteration order."""
        self._buffer.clear()
        batch.get_space_bodies(self.space, batch.BodyFields.BODY_ID, self._buffer)
        native_ids = np.frombuffer(self._buffer.int_buf(), dtype=np.uintp).astype(np.int64)
        ours = np.array([b.id for b in self.bodies], dtype=np.int64)
        by_id = np.argsort(ours)
        return by_id[np.searchsorted(ours, native_ids, sorter=by_id)]

    def set_velocities(self, velocity: FloatArray, omega: FloatArray) -> None:
        """Command the motion of all live bodies, ``velocity`` (n, 2) world-frame, m/s, and
        ``omega`` (n,) rad/s (counter-clockwise positive); the command holds until changed."""
        self._command_v = np.array(velocity, dtype=np.float64).reshape(len(self.bodies), 2)
        self._command_w = np.array(omega, dtype=np.float64).reshape(len(self.bodies))

    def step(self, dt: float) -> None:
        """Advance by ``dt`` seconds, driving every body toward its commanded motion."""
        _, _, v_now, w_now = self._state
        _pack_drive(
            self._records,
            self._native,
            MASS / dt,
            self._command_v,
            v_now,
            self.moment / dt,
            self._command_w,
            w_now,
            *_DRIVE_OFFSETS,
        )
        batch.set_space_bodies(self.space, _DRIVE, self._drive)
        self.space.step(dt)
        self._state = self._read_state()

    def state(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``(positions (n, 2) m, headings (n,) rad, velocities (n, 2) m/s, omega (n,) rad/s)``.

        Headings are the bodies' accumulated angles (not wrapped). The arrays are read-only
        and new after every step and removal, so a caller may keep them without a copy.
        """
        return self._state

    def _read_state(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
        """``state`` read from pymunk (once after each change: one batch read per tick)."""
        self._buffer.clear()
        batch.get_space_bodies(self.space, _STATE, self._buffer)
        native = np.frombuffer(self._buffer.float_buf(), dtype=np.float64)
        state = _unpack_state(
            native.reshape(len(self.bodies), _STATE_STRIDE), self._native, *_STATE_OFFSETS
        )
        for value in state:
            value.flags.writeable = False
        return state

    def remove(self, indices: IntArray) -> None:
        """Remove the bodies at ``indices`` (into the current live arrays) and their shapes."""
        doomed = set(np.asarray(indices, dtype=np.int64).tolist())
        if not doomed:
            return
        for index in sorted(doomed):
            body = self.bodies[index]
            self.space.remove(body, *body.shapes)
        keep = np.array([k not in doomed for k in range(len(self.bodies))], dtype=bool)
        self.bodies = [b for b, kept in zip(self.bodies, keep, strict=True) if kept]
        self._command_v, self._command_w = self._command_v[keep], self._command_w[keep]
        self._reorder()


@njit(cache=True, error_model="numpy")
def _pack_drive(
    records: FloatArray,
    native: IntArray,
    force_scale: float,
    command_v: FloatArray,
    v_now: FloatArray,
    torque_scale: float,
    command_w: FloatArray,
    w_now: FloatArray,
    force: int,
    torque: int,
) -> None:
    """Fill the drive records (Chipmunk's order, ``native``): ``f = m / dt (v_cmd - v)`` and
    ``tau = I / dt (w_cmd - w)``, with ``force_scale = m / dt``, ``torque_scale = I / dt``."""
    for k in range(len(native)):
        i = native[k]
        records[k, force] = force_scale * (command_v[i, 0] - v_now[i, 0])
        records[k, force + 1] = force_scale * (command_v[i, 1] - v_now[i, 1])
        records[k, torque] = torque_scale * (command_w[i] - w_now[i])


@njit(cache=True, error_model="numpy")
def _unpack_state(
    records: FloatArray, native: IntArray, position: int, angle: int, velocity: int, omega: int
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The state records (Chipmunk's order, ``native``) as ``state`` arrays in our order."""
    n = len(native)
    positions, angles = np.empty((n, 2)), np.empty(n)
    velocities, turn_rates = np.empty((n, 2)), np.empty(n)
    for k in range(n):
        i = native[k]
        positions[i, 0], positions[i, 1] = records[k, position], records[k, position + 1]
        angles[i] = records[k, angle]
        velocities[i, 0], velocities[i, 1] = records[k, velocity], records[k, velocity + 1]
        turn_rates[i] = records[k, omega]
    return positions, angles, velocities, turn_rates
