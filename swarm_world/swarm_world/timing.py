"""How a world's tick meets the robots' answers: lockstep or real time.

Lockstep: tick k waits until every live robot answered tick k, or `step_timeout` passes,
sending the views again to a process that has not answered after each quarter of it
(world_node.RESEND_EVERY); the missing answers count as lost messages and those robots stand
still. Real time (paced): a tick starts on the wall clock, ends when every live robot
answered or its period is over, and applies the newest command of each robot, late ones
included, as a real radio would; the answers that missed their tick are counted as late.
"""

from __future__ import annotations

import time

import numpy as np


class Lockstep:
    """Wait for every answer to this tick."""

    name = "lockstep"
    resends = True
    paced = False

    def takes(self, answer_tick: int, tick: int) -> bool:
        return answer_tick == tick

    def deadline(self, step_timeout: float, next_tick: float, period: float) -> float:
        return time.monotonic() + step_timeout

    def unanswered(self, commands: np.ndarray, missing: np.ndarray) -> int:
        """Robots `missing` stand still; the number of answers lost."""
        commands[missing] = 0.0
        return int(missing.size)


class RealTime:
    """Tick on the wall clock with the newest command of each robot."""

    name = "realtime"
    resends = False
    paced = True

    def takes(self, answer_tick: int, tick: int) -> bool:
        return True

    def deadline(self, step_timeout: float, next_tick: float, period: float) -> float:
        return next_tick + period

    def unanswered(self, commands: np.ndarray, missing: np.ndarray) -> int:
        """A robot that did not answer in time keeps its last command; nothing is lost."""
        return 0


TIMINGS = {t.name: t for t in (Lockstep(), RealTime())}
"""The world's `mode` values and their timing."""
