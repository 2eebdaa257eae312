"""The paper's qualitative result on a small swarm: Leader and All outlast Base."""

from __future__ import annotations

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial

SEEDS = range(5)


def survival(strategy: str, seed: int) -> float:
    """Simulated seconds until the 60-robot, 3-leader swarm disconnects."""
    scenario, params = load_trial(
        None, strategy=strategy, robots=60, leaders=3, seed=seed, max_time=120.0
    )
    return Trial(scenario, params).run().t_disconnect


def test_leader_and_all_stay_connected_clearly_longer_than_base():
    base = [survival("base", s) for s in SEEDS]
    for strategy in ("leader", "all"):
        longer = [survival(strategy, s) > 1.25 * b for s, b in zip(SEEDS, base, strict=True)]
        assert sum(longer) >= 4, (strategy, base, longer)
