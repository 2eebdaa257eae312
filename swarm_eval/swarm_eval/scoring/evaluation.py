"""Disconnection and the paper's score.

The communication graph of the live robots (range and line of sight, `swarm_world.sensing.radio`,
the same model as the world) is watched every tick. A run's disconnection is the first tick at
which that graph has more than one component; the first tick at which the leaders are no
longer in one component is recorded too. At disconnection, with L the Euclidean Steiner
minimal tree length of the leaders' positions,

    ratio_alive = L / (alive * range),   ratio_all = L / (robots * range),

to compare with 0.3215, the performance of the 3.11-approximation for relay placement.
Where and how the swarm broke is measured too (swarm_eval.scoring.diagnostics). `trial_result` turns
an outcome into the TrialResult that `swarm-sim` prints and the evaluator node writes: one
function for both ends of a run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np

from swarm_eval.scoring.diagnostics import Breakage, breakage, graph_tree_length
from swarm_eval.scoring.steiner import steiner_length
from swarm_world.scenario import Scenario
from swarm_world.sensing.radio import components, connected, links

APPROXIMATION_RATIO = 1 / 3.11
"""0.3215: the 3.11-approximation of Efrat et al. for relay placement, as a ratio."""


@dataclass
class Outcome:
    """The measured end of a run (lengths in m, times in simulated s)."""

    disconnected: bool
    tick: int
    t_disconnect: float
    alive: int
    components: int
    leaders_split_tick: int
    leader_positions: list[list[float]]
    steiner_length: float
    ratio_alive: float
    ratio_all: float
    breakage: Breakage | None = None


@dataclass
class TrialResult:
    """One trial, as `swarm-sim` prints it; the last fields say where it broke
    (swarm_eval.scoring.diagnostics.Breakage; None when it did not)."""

    strategy: str
    robots: int
    leaders: int
    failure_rate: float
    seed: int
    disconnected: bool
    t_disconnect: float
    steps: int
    alive: int
    steiner_length: float
    ratio_alive: float
    ratio_all: float
    leaders_split_t: float | None
    wall_s: float
    steps_per_s: float
    detached_robots: int | None = None
    detached_leaders: int | None = None
    gap_m: float | None = None
    gap_leader_m: float | None = None
    gap_robots: int | None = None
    thin_share: float | None = None
    tree_length: float | None = None


def trial_result(
    s: Scenario, robots: int, leaders: int, outcome: Outcome, wall: float, ticks_run: int
) -> TrialResult:
    """The result of a run of scenario `s` (strategy, seed, failure rate, tick rate) with
    `robots` and `leaders` that ended in `outcome`, after `ticks_run` ticks watched in `wall` s."""
    split = outcome.leaders_split_tick
    return TrialResult(
        strategy=s.strategy,
        robots=robots,
        leaders=leaders,
        failure_rate=s.failure_rate,
        seed=s.seed,
        disconnected=outcome.disconnected,
        t_disconnect=outcome.t_disconnect,
        steps=outcome.tick,
        alive=outcome.alive,
        steiner_length=outcome.steiner_length,
        ratio_alive=outcome.ratio_alive,
        ratio_all=outcome.ratio_all,
        leaders_split_t=split / s.tick_rate if split else None,
        wall_s=wall,
        steps_per_s=ticks_run / wall if wall > 0 else 0.0,
        **(asdict(outcome.breakage) if outcome.breakage else {}),
    )


class Evaluator:
    """Watches ground truth tick by tick and reports the first disconnection."""

    def __init__(self, robots: int, radio_range: float, robot_radius: float) -> None:
        self.robots = robots
        self.radio_range = radio_range
        self.robot_radius = robot_radius
        self.leaders_split_tick = 0
        self.outcome: Outcome | None = None
        self.last_connected: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    def observe(
        self,
        tick: int,
        time: float,
        ids: np.ndarray,
        positions: np.ndarray,
        leader_ids: np.ndarray,
        link_pairs: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Outcome | None:
        """Check one tick: ids (m,) live robots, positions (m, 2) m, leader_ids (L,) global ids.

        `link_pairs` (receiver, sender), indices into ids, may be passed when the caller already
        has the noiseless links of these positions; otherwise they are computed here.
        Returns the outcome at the first disconnection, None while connected. The leaders can
        only be apart once the graph is disconnected, so components are labelled only then.
        """
        if self.outcome is not None:
            return self.outcome
        receiver, sender = link_pairs or links(positions, self.radio_range, self.robot_radius)
        if connected(len(ids), receiver, sender):
            self.last_connected = (ids, positions, receiver, sender)
            return None
        count, labels = components(len(ids), receiver, sender)
        leader_rows = np.searchsorted(ids, leader_ids)
        if self.leaders_split_tick == 0 and np.unique(labels[leader_rows]).size > 1:
            self.leaders_split_tick = tick
        outcome = self.measure(True, tick, time, len(ids), count, positions[leader_rows])
        broke = breakage(
            positions, labels, leader_rows, receiver, self.radio_range, self.tree_length(leader_ids)
        )
        self.outcome = replace(outcome, breakage=broke)
        return self.outcome

    def tree_length(self, leader_ids: np.ndarray) -> float:
        """m, the swarm's own tree between the leaders on the last connected tick (nan if none)."""
        if self.last_connected is None:
            return float("nan")
        ids, positions, receiver, sender = self.last_connected
        rows = np.searchsorted(ids, leader_ids)
        return graph_tree_length(positions, receiver, sender, rows)

    def still_connected(
        self, tick: int, time: float, ids: np.ndarray, positions: np.ndarray, leader_ids: np.ndarray
    ) -> Outcome:
        """The outcome of a run that reached its end connected: scored at this tick."""
        rows = np.searchsorted(ids, leader_ids)
        return self.measure(False, tick, time, len(ids), 1, positions[rows])

    def measure(
        self,
        disconnected: bool,
        tick: int,
        time: float,
        alive: int,
        count: int,
        leader_positions: np.ndarray,
    ) -> Outcome:
        """The score of the leaders' positions at this tick."""
        length = steiner_length(leader_positions)
        return Outcome(
            disconnected=disconnected,
            tick=tick,
            t_disconnect=time,
            alive=alive,
            components=count,
            leaders_split_tick=self.leaders_split_tick,
            leader_positions=leader_positions.tolist(),
            steiner_length=length,
            ratio_alive=length / (alive * self.radio_range),
            ratio_all=length / (self.robots * self.radio_range),
        )
