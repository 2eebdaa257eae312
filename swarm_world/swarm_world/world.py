"""The simulated world of one trial: placement, actuation, physics, radio, failures, leaders.

World frame: x, y in m, headings in rad from +x, counter-clockwise. Body frame of a robot:
x forward, y left. Robots ``0..L-1`` are the leaders; ids are global and never reused.

One tick (``step``), for the live robots in id order:
1. sanitise the desired motion vectors (non-finite rows -> 0, norms capped at max_speed;
   each logged once per robot id);
2. differential-drive kinematics (``kinematics.drive``) for every robot except, after
   warm-up, the leaders; applied motion = motor state x per-tick wheel-noise factors;
3. after warm-up the leaders get their trajectory velocity (capped at ``leader_speed``)
   and zero turn rate instead: they have no control over their motion;
4. physics step of ``1 / tick_rate`` s (``physics.DiscPhysics``; contacts correct the
   motion, one tick of actuation delay);
5. failure draws (``failures.Failures``); failed robots leave physics and radio.

Random streams: ``SeedSequence(seed).spawn(4)`` gives independent generators for
placement, wheel noise, failures and sensing corruption, so that e.g. switching on
message loss does not change where robots start or which robots fail.

Message loss is a missed update: each receiver keeps a neighbour whose message was lost for up
to ``neighbour_timeout`` ticks with what it last received (``neighbours.NeighbourTable``).
"""

import dataclasses
import logging
import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from swarm_world.failures import Failures
from swarm_world.leaders import TRAJECTORIES
from swarm_world.motion.kinematics import DriveLimits, actuate, wheel_noise
from swarm_world.motion.physics import DiscPhysics
from swarm_world.scenario import Scenario
from swarm_world.sensing import radio
from swarm_world.sensing.neighbours import NeighbourTable

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class Sensing:
    """What the m live robots perceive in one tick (indices into ``ids`` unless noted)."""

    ids: IntArray  # (m,) global robot ids, ascending
    receiver: IntArray  # (E,) link receiver
    sender: IntArray  # (E,) link sender
    rel_pos: FloatArray  # (E, 2) sender position in the receiver's body frame, m
    rel_heading: FloatArray  # (E,) sender heading minus receiver heading, (-pi, pi], rad
    age: IntArray  # (E,) ticks since the receiver last heard the sender (0: this tick)
    velocity: FloatArray  # (m, 2) odometry: own velocity in the body frame, m/s
    omega: FloatArray  # (m,) own turn rate, rad/s
    leader: IntArray  # (m,) leader index (= global id) or -1
    leader_command: FloatArray  # (m, 2) leader's scripted velocity in its body frame, m/s


@dataclasses.dataclass(frozen=True)
class GroundTruth:
    """World-frame state of the m live robots (hidden from the robots)."""

    tick: int
    time: float  # s
    ids: IntArray  # (m,)
    positions: FloatArray  # (m, 2), m
    headings: FloatArray  # (m,), rad, wrapped to (-pi, pi]
    velocities: FloatArray  # (m, 2), m/s
    leader_ids: IntArray  # (L,)


def _rotate(vectors: FloatArray, angles: FloatArray) -> FloatArray:
    """(k, 2) vectors rotated counter-clockwise by ``angles`` (k,), rad (numpy's cos and sin)."""
    return _rotated(vectors, np.cos(angles), np.sin(angles))


@njit(cache=True, error_model="numpy")
def _rotated(vectors: FloatArray, cos: FloatArray, sin: FloatArray) -> FloatArray:
    """``_rotate`` after the cosines and sines."""
    rotated = np.empty((len(vectors), 2))
    for k in range(len(vectors)):
        x, y = vectors[k, 0], vectors[k, 1]
        rotated[k, 0], rotated[k, 1] = cos[k] * x - sin[k] * y, sin[k] * x + cos[k] * y
    return rotated


@njit(cache=True, error_model="numpy")
def _odometry(
    ids: IntArray,
    leaders: int,
    velocities: FloatArray,
    cos: FloatArray,
    sin: FloatArray,
    fixed: FloatArray,
    fixed_cos: FloatArray,
    fixed_sin: FloatArray,
) -> tuple[FloatArray, IntArray, FloatArray]:
    """The body-frame part of ``Sensing``: ``velocity`` (the world-frame ``velocities``
    rotated by the angles of ``cos``, ``sin``), ``leader`` (the id of each leader among the
    ascending ``ids``, else -1) and ``leader_command`` (``fixed`` rotated likewise in the
    first ``len(fixed)`` rows, zero elsewhere)."""
    leader = np.full(len(ids), -1, np.int64)
    for k in range(len(ids)):
        if ids[k] < leaders:
            leader[k] = ids[k]
    command = np.zeros((len(ids), 2))
    command[: len(fixed)] = _rotated(fixed, fixed_cos, fixed_sin)
    return _rotated(velocities, cos, sin), leader, command


@njit(cache=True, error_model="numpy")
def _capped(
    commands: FloatArray, norm: FloatArray, cap: float
) -> tuple[FloatArray, NDArray[np.bool_], NDArray[np.bool_], bool]:
    """Commands (m, 2) of norms ``norm`` (m,) with non-finite rows zeroed and norms capped
    at ``cap``: ``(capped, non-finite rows, rows above cap, whether any row was either)``."""
    m = len(commands)
    capped = np.empty((m, 2))
    bad, fast = np.zeros(m, np.bool_), np.zeros(m, np.bool_)
    for k in range(m):
        x, y = commands[k, 0], commands[k, 1]
        if not (math.isfinite(x) and math.isfinite(y)):
            bad[k] = True
            capped[k, 0], capped[k, 1] = 0.0, 0.0
            continue
        fast[k] = norm[k] > cap * (1.0 + 1e-9)
        scale = min(1.0, cap / max(norm[k], 1e-300))
        capped[k, 0], capped[k, 1] = x * scale, y * scale
    return capped, bad, fast, bool(bad.any() or fast.any())


class World:
    """Simulated world for one trial, built from a ``Scenario``."""

    def __init__(self, scenario: Scenario, physics: type = DiscPhysics) -> None:
        """``physics``: the contact model, DiscPhysics (pymunk) or ideal.KinematicDiscs."""
        self.scenario = scenario
        s = scenario
        placement, actuation, failing, sensing = (
            np.random.default_rng(seq) for seq in np.random.SeedSequence(s.seed).spawn(4)
        )
        self._actuation_rng, self._sensing_rng = actuation, sensing
        half = s.placement_side / 2.0
        start = placement.uniform(-half, half, size=(s.robots, 2))
        headings = placement.uniform(-np.pi, np.pi, size=s.robots)
        self.physics = physics(start, headings, s.robot_radius)
        self.failures = Failures(s.robots, s.leaders, s.failure_rate, s.tick_rate, failing)
        self.trajectory = TRAJECTORIES[s.leader_trajectory](
            s.leaders, s.leader_speed, **s.leader_params
        )
        self.limits = DriveLimits(
            max_speed=s.max_speed,
            max_accel=s.max_accel,
            max_brake=s.max_brake,
            max_turn_rate=s.max_turn_rate,
            max_turn_accel=s.max_turn_accel,
            turn_gain=s.turn_gain,
            drive_angle=s.drive_angle,
            dt=1.0 / s.tick_rate,
        )
        self.tick = 0
        self.alive = np.ones(s.robots, dtype=bool)
        self.ids = np.arange(s.robots, dtype=np.int64)
        self.leader_ids = np.arange(s.leaders, dtype=np.int64)
        self._speed = np.zeros(s.robots)  # motor state per global id, m/s
        self._turn = np.zeros(s.robots)  # motor state per global id, rad/s
        self._warned: set[tuple[int, str]] = set()
        self._leader_start: FloatArray | None = None
        self._leader_cache: tuple[int, FloatArray | None, FloatArray] = (-1, None, np.zeros(0))
        self.true_links: tuple[IntArray, IntArray] = (np.zeros(0, np.int64),) * 2
        self.neighbours = NeighbourTable(s.neighbour_timeout)
        self._read_physics()
        self._start_leaders_if_due()

    @property
    def time(self) -> float:
        """Simulated time, s."""
        return self.tick / self.scenario.tick_rate

    @property
    def scripted(self) -> bool:
        """True once warm-up is over and the leaders follow their trajectory."""
        return self._leader_start is not None

    def _read_physics(self) -> None:
        """New state arrays; positions, velocities and omega read-only (ground truth shares
        them)."""
        pos, angle, vel, omega = self.physics.state()
        for value in (pos, vel, omega):
            value.flags.writeable = False
        self.positions, self.velocities, self.omega = pos, vel, omega
        self.headings = radio.wrap_angle(angle)

    def _start_leaders_if_due(self) -> None:
        if self._leader_start is None and self.tick >= self.scenario.warmup_ticks:
            self._leader_start = self.positions[: self.scenario.leaders].copy()

    def _leader_velocity(self) -> FloatArray:
        """(L, 2) scripted world-frame leader velocity, capped at leader_speed, m/s; computed
        once per tick and positions (``sense`` and ``step`` of a tick share it, read only)."""
        tick, positions, velocity = self._leader_cache
        if tick != self.tick or positions is not self.positions:
            velocity = self._trajectory_velocity()
            self._leader_cache = (self.tick, self.positions, velocity)
        return velocity

    def _trajectory_velocity(self) -> FloatArray:
        """The trajectory's velocity, non-finite components zeroed, capped at leader_speed."""
        assert self._leader_start is not None
        s = self.scenario
        k = self.tick - s.warmup_ticks
        v = np.asarray(
            self.trajectory.velocity(
                k, k / s.tick_rate, self.positions[: s.leaders], self._leader_start
            ),
            dtype=np.float64,
        )
        v = np.where(np.isfinite(v), v, 0.0)
        return _capped(v, np.hypot(v[:, 0], v[:, 1]), s.leader_speed)[0]

    def sense(self) -> Sensing:
        """Local perception of every live robot (also stores ``true_links``)."""
        s = self.scenario
        receiver, sender = radio.links(self.positions, s.radio_range, s.robot_radius)
        self.true_links = (receiver, sender)
        rel_pos, rel_heading = radio.relative_poses(self.positions, self.headings, receiver, sender)
        receiver, sender, rel_pos, rel_heading, age = self._corrupt(
            receiver, sender, rel_pos, rel_heading
        )
        fixed = self._leader_velocity() if self.scripted else np.zeros((0, 2))
        turn, turn_fixed = -self.headings, -self.headings[: len(fixed)]
        velocity, leader, command = _odometry(
            self.ids,
            s.leaders,
            self.velocities,
            np.cos(turn),
            np.sin(turn),
            fixed,
            np.cos(turn_fixed),
            np.sin(turn_fixed),
        )
        return Sensing(
            ids=self.ids.copy(),
            receiver=receiver,
            sender=sender,
            rel_pos=rel_pos,
            rel_heading=rel_heading,
            age=age,
            velocity=velocity,
            omega=self.omega.copy(),
            leader=leader,
            leader_command=command,
        )

    def _corrupt(
        self,
        receiver: IntArray,
        sender: IntArray,
        rel_pos: FloatArray,
        rel_heading: FloatArray,
    ) -> tuple[IntArray, IntArray, FloatArray, FloatArray, IntArray]:
        """Message loss and sensing noise (each only drawn when configured non-zero).

        Each directed link's message is lost with probability message_loss; the received
        ones are measured with noise (``_measure``); the receivers' neighbour tables then
        fill in the links lost for at most neighbour_timeout ticks. Returns the delivered
        links and their age.
        """
        s = self.scenario
        if s.message_loss == 0.0:
            rel_pos, rel_heading = self._measure(rel_pos, rel_heading)
            return receiver, sender, rel_pos, rel_heading, np.zeros(len(receiver), np.int64)
        received = self._sensing_rng.random(len(receiver)) >= s.message_loss
        rel_pos, rel_heading = self._measure(rel_pos[received], rel_heading[received])
        key = self.ids[receiver] * s.robots + self.ids[sender]
        delivered, age, rel_pos, rel_heading = self.neighbours.deliver(
            key, received, rel_pos, rel_heading, self.tick
        )
        return receiver[delivered], sender[delivered], rel_pos, rel_heading, age

    def _measure(
        self, rel_pos: FloatArray, rel_heading: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Sensing noise on k received links.

        Bearing: rotated by N(0, bearing_noise); distance: scaled by max(0, 1 + N(0,
        distance_noise)); relative heading: + N(0, heading_noise), re-wrapped.
        """
        s, rng = self.scenario, self._sensing_rng
        if s.bearing_noise > 0.0:
            rel_pos = _rotate(rel_pos, rng.normal(0.0, s.bearing_noise, len(rel_pos)))
        if s.distance_noise > 0.0:
            scale = np.maximum(0.0, 1.0 + rng.normal(0.0, s.distance_noise, len(rel_pos)))
            rel_pos = rel_pos * scale[:, None]
        if s.heading_noise > 0.0:
            noise = rng.normal(0.0, s.heading_noise, len(rel_pos))
            rel_heading = radio.wrap_angle(rel_heading + noise)
        return rel_pos, rel_heading

    def _sanitise(self, commands: FloatArray) -> FloatArray:
        """(m, 2) commands with non-finite rows zeroed and norms capped at max_speed, each
        logged once per robot id."""
        cmd = np.ascontiguousarray(commands, dtype=np.float64)
        if cmd.shape != (len(self.ids), 2):
            raise ValueError(f"commands: expected shape {(len(self.ids), 2)}, got {cmd.shape}")
        cap = self.scenario.max_speed
        cmd, bad, fast, flagged = _capped(cmd, np.hypot(cmd[:, 0], cmd[:, 1]), cap)
        if flagged:
            self._warn_once(bad, "non-finite motion command replaced by zero")
            self._warn_once(fast, f"motion command above {cap:g} m/s clamped")
        return cmd

    def _warn_once(self, rows: np.ndarray, problem: str) -> None:
        """Log `problem` for the robots of the live rows `rows` not yet warned about it."""
        for robot in self.ids[rows].tolist():
            if (robot, problem) not in self._warned:
                self._warned.add((robot, problem))
                _log.warning("robot %d: %s", robot, problem)

    def step(self, commands: FloatArray) -> IntArray:
        """Advance one tick under ``commands`` (m, 2), the desired motion vectors of the live
        robots in ``ids`` order, each in its robot's body frame, m/s; returns the global ids
        of the robots that failed (and were removed) in this tick."""
        s = self.scenario
        cmd = self._sanitise(commands)
        factors = wheel_noise(self._actuation_rng, s.robots, s.speed_noise, s.turn_noise)
        fixed = self._leader_velocity() if self.scripted else np.zeros((0, 2))
        motor = (self._speed, self._turn)
        velocity, omega = actuate(motor, self.ids, cmd, factors, self.headings, fixed, self.limits)
        self.physics.set_velocities(velocity, omega)
        self.physics.step(1.0 / s.tick_rate)
        self._read_physics()
        self.tick += 1
        failed = self._fail()
        self._start_leaders_if_due()
        return failed

    def _fail(self) -> IntArray:
        """Draw this tick's failures and remove the failed robots from the world."""
        failed = self.failures.draw(self.alive)
        self.remove(failed)
        return failed

    def remove(self, failed: IntArray) -> None:
        """Take live robots (global ids, ascending) out of physics and radio for good."""
        if len(failed):
            local = np.searchsorted(self.ids, failed)
            self.physics.remove(local)
            self.alive[failed] = False
            keep = np.ones(len(self.ids), dtype=bool)
            keep[local] = False
            self.ids = self.ids[keep]
            self._read_physics()

    def ground_truth(self) -> GroundTruth:
        """The world-frame state of the live robots: copies, or the world's read-only arrays
        of this tick (positions, velocities), which later ticks replace but never change."""
        return GroundTruth(
            tick=self.tick,
            time=self.time,
            ids=self.ids.copy(),
            positions=self.positions,
            headings=self.headings.copy(),
            velocities=self.velocities,
            leader_ids=self.leader_ids.copy(),
        )
