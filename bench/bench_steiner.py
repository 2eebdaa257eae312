"""Benchmark the exact Steiner tree solver (`swarm_eval.scoring.steiner.steiner_tree`).

For each number of terminals n, `--cases` seeded point sets, uniform in a 100 m square, are
solved once each after a short untimed warm-up. Printed per n: mean, median, 95th percentile
and maximum milliseconds per solve, and the mean SMT / MST ratio as a sanity check. The machine
load (`os.getloadavg`) is printed too: on a shared machine compare numbers of one run only.

Run: .venv/bin/python bench/bench_steiner.py [--sizes 3 4 5 6 7 8] [--cases 200] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

from swarm_eval.scoring.steiner import mst_length, steiner_tree


def _time_solves(sets: list[np.ndarray]) -> tuple[np.ndarray, float]:
    """Milliseconds per solve and the mean SMT / MST ratio."""
    for points in sets[:5]:
        steiner_tree(points)
    times, ratios = [], []
    for points in sets:
        start = time.perf_counter()
        tree = steiner_tree(points)
        times.append(1e3 * (time.perf_counter() - start))
        ratios.append(tree.length / mst_length(points))
    return np.array(times), float(np.mean(ratios))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[3, 4, 5, 6, 7, 8])
    parser.add_argument("--cases", type=int, default=200, help="point sets per size")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    rng = np.random.default_rng(args.seed)
    print(f"load average {os.getloadavg()[0]:.2f}, {args.cases} random sets per n")
    print(f"{'n':>3} {'mean ms':>8} {'median':>8} {'p95':>8} {'max':>8} {'SMT/MST':>8}")
    for n in args.sizes:
        sets = [rng.uniform(0.0, 100.0, size=(n, 2)) for _ in range(args.cases)]
        times, ratio = _time_solves(sets)
        print(
            f"{n:>3} {times.mean():8.2f} {np.median(times):8.2f} "
            f"{np.percentile(times, 95):8.2f} {times.max():8.2f} {ratio:8.4f}"
        )


if __name__ == "__main__":
    main()
