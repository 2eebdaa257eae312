"""How a world's tick meets the robots' answers: lockstep or real time.

Lockstep: tick k waits until every live robot answered tick k, or `step_timeout` passes,
sending the views again to a process that has not answered after each quarter of it
(world_node.RESEND_EVERY); the missing answers count as lost messages and those robots stand
still. Real time: a tick lasts
one period of wall time and applies the newest command of each robot, late ones included, as
a real radio would.
"""

from __future__ import annotations

import time

import numpy as np


class Lockstep:
    """Wait for every answer to this tick."""

    name = "lockstep"
    resends = True

    def takes(self, answer_tick: int, tick: int) -> bool:
        return answer_tick == tick

    def deadline(self, step_timeout: float, next_tick: float, period: float) -> float:
        return time.monotonic() + step_timeout

    def complete(self, answered: np.ndarray) -> bool:
        """The tick may end early: every live robot answered."""
        return bool(answered.all())

    def unanswered(self, commands: np.ndarray, missing: np.ndarray) -> int:
        """Robots `missing` stand still; the number of answers lost."""
        commands[missing] = 0.0
        return int(missing.size)


class RealTime:
    """Tick on the wall clock with the newest command of each robot."""

    name = "realtime"
    resends = False

    def takes(self, answer_tick: int, tick: int) -> bool:
        return True

    def deadline(self, step_timeout: float, next_tick: float, period: float) -> float:
        return next_tick + period

    def complete(self, answered: np.ndarray) -> bool:
        return False

    def unanswered(self, commands: np.ndarray, missing: np.ndarray) -> int:
        """A robot that did not answer keeps its last command; nothing is counted lost."""
        return 0


TIMINGS = {t.name: t for t in (Lockstep(), RealTime())}
"""The world's `mode` values and their timing."""
