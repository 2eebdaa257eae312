"""Benchmark the world's share of a headless tick (`swarm_eval.experiments.engine.Trial.step`,
strategy All).

For each swarm size N (the arena scales with N) the trial runs `--warmup` untimed ticks, then
`--ticks` ticks during which the world's stages are timed in CPU time of this thread (robust
on a shared machine, where wall time depends on the other processes):

    radio       radio.links: range and line of sight of all pairs
    poses       radio.relative_poses: every link's relative position and heading
    sense       the rest of World.sense (odometry, leader commands, noise, neighbour table)
    view        Medium.views: the local views of all live robots
    evaluator   World.ground_truth + Evaluator.observe: connectivity of the true links
    physics     DiscPhysics.step + DiscPhysics.state: pymunk
    step        the rest of World.step: commands, kinematics, wheel noise, failures
    tick        the whole of Trial.step, controller included

Printed per N: us per tick of each stage, the world's share of the tick and the world's cost
per robot-step. Run the same script against another checkout (PYTHONPATH) to compare.

Run: .venv/bin/python bench/bench_world.py [--robots 100 400 1600 10000]
"""

from __future__ import annotations

import argparse
import os
import time
from collections import defaultdict
from collections.abc import Callable

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_world import world
from swarm_world.motion import physics
from swarm_world.sensing import radio

WORLD = ("radio", "poses", "sense", "view", "evaluator", "physics", "step")


class CpuClock:
    """Accumulated thread CPU time per stage, s; nested stages are subtracted from outer ones."""

    def __init__(self) -> None:
        self.total: defaultdict[str, float] = defaultdict(float)
        self.stack: list[float] = []
        self.on = False

    def wrap(self, stage: str, function: Callable) -> Callable:
        def timed(*args: object, **kwargs: object) -> object:
            if not self.on:
                return function(*args, **kwargs)
            self.stack.append(0.0)
            start = time.thread_time()
            try:
                return function(*args, **kwargs)
            finally:
                spent = time.thread_time() - start
                inner = self.stack.pop()
                self.total[stage] += spent - inner
                if self.stack:
                    self.stack[-1] += spent

        return timed


def instrument(trial: Trial, clock: CpuClock) -> list[tuple[object, str, Callable]]:
    """Wrap the world's stages; returns what to restore."""
    patched = [
        (radio, "links", "radio"),
        (radio, "relative_poses", "poses"),
        (world.radio, "links", "radio"),
        (physics.DiscPhysics, "step", "physics"),
        (physics.DiscPhysics, "state", "physics"),
    ]
    saved = []
    for owner, name, stage in patched:
        saved.append((owner, name, getattr(owner, name)))
        setattr(owner, name, clock.wrap(stage, getattr(owner, name)))
    w = trial.world
    w.sense = clock.wrap("sense", w.sense)
    w.step = clock.wrap("step", w.step)
    w.ground_truth = clock.wrap("evaluator", w.ground_truth)
    trial.evaluator.observe = clock.wrap("evaluator", trial.evaluator.observe)
    trial.medium.views = clock.wrap("view", trial.medium.views)
    trial.step = clock.wrap("tick", trial.step)
    return saved


def measure(robots: int, warmup: int, ticks: int) -> dict[str, float]:
    scenario, params = load_trial(
        None, strategy="all", robots=robots, leaders=5, max_time=(warmup + ticks + 60) / 60.0
    )
    trial = Trial(scenario, params)
    clock = CpuClock()
    saved = instrument(trial, clock)
    try:
        for _ in range(warmup):
            if trial.step() is not None:
                raise RuntimeError(f"N={robots}: the swarm disconnected during warm-up")
        alive = len(trial.world.ids)
        clock.on = True
        done = 0
        while done < ticks and trial.step() is None:
            done += 1
    finally:
        for owner, name, function in saved:
            setattr(owner, name, function)
    row = {stage: clock.total[stage] / max(done, 1) * 1e6 for stage in (*WORLD, "tick")}
    row["tick"] += sum(row[stage] for stage in WORLD)  # nested stages were subtracted
    row.update(robots=robots, alive=alive, ticks=done)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[100, 400, 1600, 10000])
    parser.add_argument("--warmup", type=int, default=200, help="untimed ticks first")
    parser.add_argument("--ticks", type=int, default=200, help="timed ticks")
    args = parser.parse_args()
    load = os.getloadavg()
    print(f"load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    print(f"{'N':>6}" + "".join(f" {s:>9}" for s in (*WORLD, "tick")) + "  world  us/r-step")
    for n in args.robots:
        row = measure(n, args.warmup, max(10, args.ticks * 400 // max(n, 400)))
        world_us = sum(row[s] for s in WORLD)
        print(
            f"{n:6d}"
            + "".join(f" {row[s]:9.1f}" for s in (*WORLD, "tick"))
            + f"  {world_us / row['tick']:5.0%}  {world_us / row['alive']:8.3f}"
        )
    load = os.getloadavg()
    print(f"load average after:  {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}  (stages: us CPU/tick)")


if __name__ == "__main__":
    main()
