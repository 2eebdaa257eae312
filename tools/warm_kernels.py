"""Compile the controller's and the world's kernels into numba's cache, so that no process
compiles them.

`make setup` runs it with --fresh whenever a module of swarm_robot or swarm_world changed. The
kernels are compiled for the argument types of the first call and cached in `__pycache__`
next to their source (also behind colcon's --symlink-install). numba notices a changed source
file only for the functions defined in it, not for their callers in other modules (a kernel
calling `neighbourhood.segment_sum` keeps the old one compiled in), so --fresh first deletes
both packages' whole caches. Each strategy then decides once for a made-up batch
(`controller.warm_up`), in the one layout every producer's views are brought to
(`LocalView.compiled_layout`); the topics' codec (swarm_robot.cdr) runs once, and a small
headless trial with failures, sensing noise and message loss runs past its warm-up to its
end, so that the world's kernels (radio, kinematics, physics records, failures, medium, and the
world node's distinct broadcasts of a batch) and the evaluator's are cached too.

Run: .venv/bin/python tools/warm_kernels.py [--fresh]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import swarm_robot
import swarm_world
from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_robot import controller, wire
from swarm_robot.params import STRATEGIES, ControllerParams
from swarm_world.sensing.medium import distinct_heard

PACKAGES = tuple(Path(package.__file__).resolve().parent for package in (swarm_robot, swarm_world))

WORLD_TRIAL = {
    "robots": 16,
    "leaders": 5,
    "warmup_ticks": 5,
    "max_time": 1.0,
    "failure_rate": 0.5,
    "bearing_noise": 0.05,
    "distance_noise": 0.05,
    "heading_noise": 0.05,
    "message_loss": 0.1,
}
"""A trial that reaches every world kernel in a second of simulated time."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fresh", action="store_true", help="delete the cache first")
    if parser.parse_args().fresh:
        for package in PACKAGES:
            for path in (*package.rglob("__pycache__/*.nbi"), *package.rglob("__pycache__/*.nbc")):
                path.unlink()
    start = time.perf_counter()
    for strategy in STRATEGIES:
        controller.warm_up(5, ControllerParams.preset(strategy))
    wire.warm_up(5)
    trial = Trial(*load_trial(None, strategy="all", **WORLD_TRIAL))
    trial.run()
    distinct_heard(trial.medium.views(trial.world.sense(), trial.broadcasts, trial.tick))
    spent = time.perf_counter() - start
    print(f"warm_kernels: the rules' and the world's kernels compiled or loaded in {spent:.1f} s")


if __name__ == "__main__":
    main()
