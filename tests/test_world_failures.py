"""Failure draws: per-second rate, immune leaders, reproducibility."""

import numpy as np

from swarm_world.failures import Failures, tick_probability


def failure_ticks(rate, robots=2000, leaders=5, ticks=60, seed=0, alive=None):
    """Tick at which each robot failed (-1: survived)."""
    failures = Failures(robots, leaders, rate, 60, np.random.default_rng(seed))
    alive = np.ones(robots, dtype=bool) if alive is None else alive.copy()
    when = np.full(robots, -1)
    for tick in range(ticks):
        failed = failures.draw(alive)
        assert np.all(alive[failed])
        alive[failed] = False
        when[failed] = tick
    return when


def test_tick_probability_compounds_to_the_rate():
    for rate in (0.0, 3e-4, 0.008, 0.5, 1.0):
        assert np.isclose(1.0 - (1.0 - tick_probability(rate, 60)) ** 60, rate)


def test_rate_zero_never_fails():
    assert np.all(failure_ticks(0.0, ticks=600) == -1)


def test_leaders_never_fail():
    when = failure_ticks(1.0, ticks=3)
    assert np.all(when[:5] == -1) and np.all(when[5:] == 0)


def test_survival_over_one_second_matches_the_rate():
    survived = np.mean(failure_ticks(0.5, robots=4005)[5:] == -1)
    assert abs(survived - 0.5) < 4 * np.sqrt(0.25 / 4000)


def test_same_seed_same_failures_independent_of_others():
    a = failure_ticks(0.3, seed=9)
    assert np.array_equal(a, failure_ticks(0.3, seed=9))
    assert not np.array_equal(a, failure_ticks(0.3, seed=10))
    alive = np.ones(2000, dtype=bool)
    alive[1000:] = False  # half the swarm gone: the others' draws do not move
    b = failure_ticks(0.3, seed=9, alive=alive)
    assert np.array_equal(b[:1000], a[:1000]) and np.all(b[1000:] == -1)
