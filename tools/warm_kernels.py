"""Compile the controller's kernels into numba's cache, so that no process compiles them.

`make setup` runs it with --fresh whenever a module of swarm_robot changed. The
kernels are compiled for the argument types of the first call and cached in `__pycache__`
next to their source (also behind colcon's --symlink-install). numba notices a changed source
file only for the functions defined in it, not for their callers in other modules (a kernel
calling `neighbourhood.segment_sum` keeps the old one compiled in), so --fresh first deletes
the package's whole cache. Each strategy then decides once for a made-up batch
(`controller.warm_up`), in the one layout every producer's views are brought to
(`LocalView.compiled_layout`); the per-robot topics' codec (swarm_robot.cdr) runs once too.

Run: .venv/bin/python tools/warm_kernels.py [--fresh]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import swarm_robot
from swarm_robot import controller, wire
from swarm_robot.params import STRATEGIES, ControllerParams

PACKAGE = Path(swarm_robot.__file__).resolve().parent


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fresh", action="store_true", help="delete the cache first")
    if parser.parse_args().fresh:
        for path in (*PACKAGE.rglob("__pycache__/*.nbi"), *PACKAGE.rglob("__pycache__/*.nbc")):
            path.unlink()
    start = time.perf_counter()
    for strategy in STRATEGIES:
        controller.warm_up(5, ControllerParams.preset(strategy))
    wire.warm_up(5)
    spent = time.perf_counter() - start
    print(f"warm_kernels: the controller's kernels compiled or loaded in {spent:.1f} s")


if __name__ == "__main__":
    main()
