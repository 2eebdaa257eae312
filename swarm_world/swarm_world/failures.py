"""Random robot failures, drawn once per tick.

A robot that is not a leader fails in a tick with ``p_tick = 1 - (1 - rate)^(1 / tick_rate)``,
so that it fails within one simulated second with probability ``rate``. Leaders never fail.
Every tick draws one uniform number per robot of the original swarm (dead or alive), so a
robot's failure draws do not depend on which other robots are alive: with the same seed,
the same robot fails at the same tick under every controller, as long as it is alive.
Failed robots are removed from physics and radio entirely (the world does that).
The draws are numpy's; which robots they fail is one compiled kernel.
"""

import numpy as np
from numba import njit
from numpy.typing import NDArray


def tick_probability(rate: float, tick_rate: int) -> float:
    """Per-tick failure probability from ``rate`` (per simulated second) at ``tick_rate`` Hz."""
    return float(-np.expm1(np.log1p(-rate) / tick_rate)) if rate < 1.0 else 1.0


class Failures:
    """Per-tick failure draws for a swarm of ``robots`` robots, robots 0..leaders-1 immune."""

    def __init__(
        self, robots: int, leaders: int, rate: float, tick_rate: int, rng: np.random.Generator
    ) -> None:
        self.p_tick = tick_probability(rate, tick_rate)
        self.leaders = leaders
        self.rng = rng

    def draw(self, alive: NDArray[np.bool_]) -> NDArray[np.int64]:
        """Global ids of the robots that fail this tick; alive (robots,) is True for the robots
        still in the world."""
        return _failed(self.rng.random(len(alive)), alive, self.leaders, self.p_tick)


@njit(cache=True, error_model="numpy")
def _failed(
    u: NDArray[np.float64], alive: NDArray[np.bool_], leaders: int, p_tick: float
) -> NDArray[np.int64]:
    """Ascending ids ``k >= leaders`` with ``alive[k]`` and draw ``u[k] < p_tick``."""
    failed = np.empty(len(u), np.int64)
    count = 0
    for k in range(leaders, len(u)):
        if alive[k] and u[k] < p_tick:
            failed[count] = k
            count += 1
    return failed[:count].copy()
