"""Scripted leader motion: pluggable trajectories, chosen by name in the scenario.

After warm-up the world sets each leader's velocity to ``trajectory.velocity(...)``
(world frame, m/s), clamped to the scenario's ``leader_speed``; leaders have no control
over their own motion. Paper law ("radial"): each leader moves straight away from the
origin (the centre of the initial placement) at the cap speed, ``v_l = s * p_l / |p_l|``,
with ``p_l`` its position when the scripted motion starts.

Adding a trajectory: write a class with ``__init__(self, leaders: int, speed: float,
**params)`` (raise ``ValueError``/``TypeError`` on bad params; the scenario turns them into a
``ConfigError``) and the ``velocity`` method of ``LeaderTrajectory``, then register it in
``TRAJECTORIES``. A scenario selects it with ``leader_trajectory: <name>`` and passes
``leader_params: {...}`` as the keyword arguments.
"""

import math
from collections.abc import Callable, Sequence
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


class LeaderTrajectory(Protocol):
    """Velocity law of the L leaders."""

    def velocity(
        self, tick: int, time: float, positions: FloatArray, initial: FloatArray
    ) -> FloatArray:
        """(L, 2) world-frame leader velocities, m/s, each of norm <= the speed cap.

        tick counts the ticks since the scripted motion started (0 on its first tick), time
        the seconds since then; positions (L, 2) are the leaders' current positions and
        initial (L, 2) those when the scripted motion started, world frame, m.
        """
        ...


class Radial:
    """Straight away from the origin at ``speed``; direction fixed by the start position.

    A leader starting exactly at the origin uses the angle ``2 pi l / L`` (leader ``l``).
    The velocities are computed once per start (``initial``) and reused.
    """

    def __init__(self, leaders: int, speed: float) -> None:
        self.leaders = leaders
        self.speed = speed
        self._start: bytes | None = None
        self._velocities = np.zeros((0, 2))

    def velocity(
        self, tick: int, time: float, positions: FloatArray, initial: FloatArray
    ) -> FloatArray:
        start = np.asarray(initial, dtype=np.float64).tobytes()
        if start != self._start:
            self._start, self._velocities = start, self._radial(initial)
        return self._velocities.copy()

    def _radial(self, initial: FloatArray) -> FloatArray:
        norm = np.hypot(initial[:, 0], initial[:, 1])
        fallback = 2.0 * np.pi * np.arange(len(initial)) / max(self.leaders, 1)
        at_origin = norm == 0.0
        direction = initial / np.where(at_origin, 1.0, norm)[:, None]
        direction[at_origin] = np.column_stack((np.cos(fallback), np.sin(fallback)))[at_origin]
        return self.speed * direction


class FixedDirections:
    """Each leader ``l`` moves at ``speed`` along the world-frame angle ``angles[l]`` (rad)."""

    def __init__(self, leaders: int, speed: float, angles: Sequence[float]) -> None:
        values = [float(a) for a in angles]
        if len(values) != leaders or not all(math.isfinite(a) for a in values):
            raise ValueError(f"angles: need {leaders} finite angles (rad), got {angles!r}")
        self.velocities = speed * np.column_stack((np.cos(values), np.sin(values)))

    def velocity(
        self, tick: int, time: float, positions: FloatArray, initial: FloatArray
    ) -> FloatArray:
        return self.velocities.copy()


TrajectoryFactory = Callable[..., LeaderTrajectory]
"""``factory(leaders: int, speed: float, **leader_params) -> LeaderTrajectory``."""

TRAJECTORIES: dict[str, TrajectoryFactory] = {
    "radial": Radial,
    "fixed_directions": FixedDirections,
}
