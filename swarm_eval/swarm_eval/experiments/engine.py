"""The headless engine: the world and every robot's rules in one process, at numpy speed.

Each tick: the world senses (links, relative poses, odometry), every live robot's local view
is assembled from that and the broadcasts of the previous tick (of the tick a neighbour was
last heard, when its messages were lost; `swarm_world.sensing.medium.Medium`), all robots decide in
one batched call of the controller (the same code the ROS 2 robot nodes run), the world applies
the commands, and the evaluator checks connectivity on the tick's noiseless links.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from swarm_eval.config import controller_params
from swarm_eval.scoring.evaluation import Evaluator, Outcome, TrialResult, trial_result
from swarm_robot import controller
from swarm_robot.local_view import Broadcast
from swarm_robot.params import ControllerParams
from swarm_world.motion.physics import DiscPhysics
from swarm_world.scenario import Scenario
from swarm_world.sensing.medium import Medium
from swarm_world.world import World


class Trial:
    """One run of a scenario with a controller, from placement to disconnection."""

    def __init__(
        self,
        scenario: Scenario,
        params: ControllerParams | None = None,
        physics: type = DiscPhysics,
    ) -> None:
        self.scenario = scenario
        self.params = params or controller_params(scenario)
        self.world = World(scenario, physics)
        self.broadcasts = Broadcast.initial(scenario.robots, scenario.leaders)
        self.medium = Medium(scenario)
        self.evaluator = Evaluator(scenario.robots, scenario.radio_range, scenario.robot_radius)
        self.tick = 0

    def step(self) -> Outcome | None:
        """Advance one tick; the outcome once the swarm has disconnected."""
        sensing = self.world.sense()
        if self.tick >= self.scenario.warmup_ticks:
            truth = self.world.ground_truth()
            outcome = self.evaluator.observe(
                self.tick,
                truth.time,
                truth.ids,
                truth.positions,
                truth.leader_ids,
                self.world.true_links,
            )
            if outcome is not None:
                return outcome
        view = self.medium.views(sensing, self.broadcasts, self.tick)
        decision = controller.step(view, self.params)
        self.broadcasts.put(sensing.ids, decision.broadcast)
        self.world.step(decision.command)
        self.tick += 1
        return None

    def run(self, on_tick: Callable[[Trial], None] | None = None) -> TrialResult:
        """Run to disconnection or max_time; `on_tick` is called after every tick."""
        start = time.perf_counter()
        limit = int(round(self.scenario.max_time * self.scenario.tick_rate))
        outcome = None
        while outcome is None and self.tick < limit:
            outcome = self.step()
            if on_tick is not None:
                on_tick(self)
        if outcome is None:
            truth = self.world.ground_truth()
            outcome = self.evaluator.still_connected(
                self.tick, truth.time, truth.ids, truth.positions, truth.leader_ids
            )
        s = self.scenario
        wall = time.perf_counter() - start
        return trial_result(s, s.robots, s.leaders, outcome, wall, self.tick)
