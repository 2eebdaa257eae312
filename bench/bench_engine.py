"""Benchmark the headless engine (`swarm_eval.experiments.engine.Trial`): 5 leaders, any
`--strategy`.

For each swarm size N (the arena scales with N) the trial first runs `--warmup` ticks of
settling untimed, then `--ticks` timed ticks of `Trial.step`. Printed per N: steps/s, the cost
per robot-step (us) and where a tick goes:

    sense       World.sense: radio links, relative poses, odometry
    evaluation  World.ground_truth + Evaluator.observe: connectivity of the true links
    view        Medium.views: the local views of all live robots
    controller  controller.step: every robot's rules, one batched call
    world       World.step: kinematics, physics, failures
    other       the rest of Trial.step (storing the broadcasts)

The stages are timed by wrapping the functions Trial.step calls, so Trial.step runs unchanged.
With --kernels the compiled rules the controller calls from Python are timed the same way,
each on its own (us per tick, ns per link; calls between kernels are compiled in, so a kernel's
time includes its callees), after the warm-up has compiled or loaded them.
The machine load (`os.getloadavg`) is printed with the results, and `cpu` is the share of the
wall time the process had a processor (cpu st/s: steps per second of process time). On a shared
machine compare ratios measured in one run, or the best of alternating runs, not numbers of
different sessions.

Run: .venv/bin/python bench/bench_engine.py [--robots 100 400 1600 10000] [--strategy stretch]
[--profile] [--kernels]
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import time
from collections import defaultdict
from collections.abc import Callable
from types import ModuleType, SimpleNamespace

from numba.core.registry import CPUDispatcher

from swarm_eval.config import load_trial
from swarm_eval.experiments import engine
from swarm_eval.experiments.engine import Trial
from swarm_robot import controller, local_view
from swarm_robot.params import STRATEGIES
from swarm_robot.rules import (
    boundary,
    critical,
    demand,
    density,
    flocking,
    gabriel,
    leader,
    neighbourhood,
    tension,
    thickness,
)

STAGES = ("sense", "evaluation", "view", "controller", "world")


class Clock:
    """Accumulated wall time per stage, s."""

    def __init__(self) -> None:
        self.total: defaultdict[str, float] = defaultdict(float)
        self.on = False

    def wrap(self, stage: str, function: Callable) -> Callable:
        """`function`, timed under `stage` while the clock is on."""

        def timed(*args: object, **kwargs: object) -> object:
            if not self.on:
                return function(*args, **kwargs)
            start = time.perf_counter()
            try:
                return function(*args, **kwargs)
            finally:
                self.total[stage] += time.perf_counter() - start

        return timed


def instrument(trial: Trial, clock: Clock) -> None:
    """Wrap the stages of `trial.step` (module attributes of the engine, bound methods)."""
    world = trial.world
    world.sense = clock.wrap("sense", world.sense)
    world.step = clock.wrap("world", world.step)
    world.ground_truth = clock.wrap("evaluation", world.ground_truth)
    trial.evaluator.observe = clock.wrap("evaluation", trial.evaluator.observe)
    trial.medium.views = clock.wrap("view", trial.medium.views)
    engine.controller = SimpleNamespace(step=clock.wrap("controller", controller.step))


RULES = (boundary, controller, critical, demand, density, flocking, gabriel, leader, local_view)
RULES += (neighbourhood, tension, thickness)


def instrument_kernels(clock: Clock) -> list[tuple[ModuleType, str, CPUDispatcher]]:
    """Wrap every kernel of the rule modules as a module attribute (what their Python code
    calls), timed under "module.kernel"; the (module, name, kernel) to put back."""
    wrapped = []
    for module in RULES:
        for name, value in vars(module).items():
            if isinstance(value, CPUDispatcher) and value.__module__ == module.__name__:
                short = f"{module.__name__.rsplit('.', 1)[-1]}.{name}"
                setattr(module, name, clock.wrap(short, value))
                wrapped.append((module, name, value))
    return wrapped


def restore(kernels: list[tuple[ModuleType, str, CPUDispatcher]]) -> None:
    """Undo the module-level wrapping of `instrument` and `instrument_kernels`."""
    engine.controller = controller
    for module, name, value in kernels:
        setattr(module, name, value)


def make_trial(strategy: str, robots: int, warmup: int, ticks: int) -> Trial:
    scenario, params = load_trial(
        None, strategy=strategy, robots=robots, leaders=5, max_time=(warmup + ticks + 60) / 60.0
    )
    return Trial(scenario, params)


def run_ticks(trial: Trial, ticks: int) -> int:
    """Step `ticks` times or until the trial ends; the number of ticks done."""
    for done in range(ticks):
        if trial.step() is not None:
            return done
    return ticks


def measure(
    strategy: str, robots: int, warmup: int, ticks: int, profile: bool, split: bool
) -> dict[str, float]:
    """Steps/s, us per robot-step and the per-stage share of one size (`split`: and the time
    of each kernel, printed)."""
    trial = make_trial(strategy, robots, warmup, ticks)
    clock = Clock()
    instrument(trial, clock)
    kernels: list[tuple[ModuleType, str, CPUDispatcher]] = []
    try:
        if run_ticks(trial, warmup) < warmup:
            raise RuntimeError(f"N={robots}: the swarm disconnected during warm-up")
        if split:
            kernels = instrument_kernels(clock)
        alive = len(trial.world.ids)
        profiler = cProfile.Profile() if profile else None
        clock.on = True
        start, cpu_start = time.perf_counter(), time.process_time()
        if profiler:
            profiler.enable()
        done = run_ticks(trial, ticks)
        if profiler:
            profiler.disable()
        wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    finally:
        restore(kernels)
    if done < ticks:
        print(f"N={robots}: disconnected after {done} timed ticks")
    row = {
        "robots": robots,
        "alive": alive,
        "links": len(trial.world.true_links[0]) / max(alive, 1),
        "steps_s": done / wall,
        "us_robot": wall / max(done * alive, 1) * 1e6,
        "cpu_steps_s": done / cpu,
        "cpu": cpu / wall,
    }
    row.update({stage: clock.total[stage] / wall for stage in STAGES})
    row["other"] = 1.0 - sum(row[stage] for stage in STAGES)
    if profiler:
        print(f"--- cProfile, N={robots}, {done} ticks (tottime)")
        pstats.Stats(profiler).sort_stats("tottime").print_stats(25)
    if split:
        print_kernels(clock, robots, done, len(trial.world.true_links[0]))
    return row


def print_kernels(clock: Clock, robots: int, ticks: int, links: int) -> None:
    """The kernels' time per tick and per link, largest first."""
    print(f"--- kernels, N={robots}, {ticks} ticks, {links} links (us/tick, ns/link)")
    timed = [(name, total) for name, total in clock.total.items() if name not in STAGES]
    for name, total in sorted(timed, key=lambda item: -item[1]):
        per_tick = total / max(ticks, 1)
        print(f"  {name:32s} {per_tick * 1e6:9.1f} {per_tick / max(links, 1) * 1e9:7.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, nargs="+", default=[100, 400, 1600, 10000])
    parser.add_argument("--warmup", type=int, default=300, help="untimed ticks first")
    parser.add_argument("--ticks", type=int, default=300, help="timed ticks")
    parser.add_argument("--profile", action="store_true", help="print the top cProfile entries")
    parser.add_argument("--kernels", action="store_true", help="print each kernel's time")
    parser.add_argument("--strategy", choices=STRATEGIES, default="all")
    args = parser.parse_args()
    load = os.getloadavg()
    rows = [
        measure(args.strategy, n, args.warmup, args.ticks, args.profile, args.kernels)
        for n in args.robots
    ]
    print(f"strategy {args.strategy}")
    print(f"load average before: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    header = f"{'N':>5} {'links/r':>7} {'steps/s':>8} {'us/r-step':>9} {'cpu st/s':>8} {'cpu':>5}"
    print(header + "".join(f" {s:>10}" for s in (*STAGES, "other")))
    for row in rows:
        line = (
            f"{row['robots']:5d} {row['links']:7.1f} {row['steps_s']:8.1f} {row['us_robot']:9.2f}"
            f" {row['cpu_steps_s']:8.1f} {row['cpu']:5.0%}"
        )
        print(line + "".join(f" {row[s]:10.1%}" for s in (*STAGES, "other")))
    load = os.getloadavg()
    print(f"load average after:  {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")


if __name__ == "__main__":
    main()
