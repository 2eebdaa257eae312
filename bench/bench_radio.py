"""Benchmark radio.links on jittered hexagonal lattices (spacing 0.6 m) of 100 to 10,000 robots.

Robot ids are shuffled over the lattice, as in a trial (placement is random). The calls cycle
through 8 placements (the same lattice, jittered anew): a processor's branch predictor learns
the branches of a single placement repeated, which a trial, whose robots move, never repeats
(it made the branchy radio kernel of a946f32 look 15-25% faster). Times are the best of 5
rounds in thread CPU time, so that other processes on the machine count less.

Run: .venv/bin/python bench/bench_radio.py
"""

import time

import numpy as np

from swarm_world.sensing.radio import links

SPACING = 0.6
RANGE = 1.2
RADIUS = 0.05


def hex_lattice(n: int, rng: np.random.Generator) -> np.ndarray:
    """(n, 2) points of a hexagonal lattice of spacing SPACING, jittered by +-0.1*SPACING, m."""
    side = int(np.ceil(np.sqrt(n)))
    row, col = np.divmod(np.arange(n), side)
    x = (col + 0.5 * (row % 2)) * SPACING
    y = row * SPACING * np.sqrt(3.0) / 2.0
    return np.column_stack((x, y)) + rng.uniform(-0.1, 0.1, (n, 2)) * SPACING


def ms_per_call(placements: list[np.ndarray], repeats: int) -> float:
    """Best-of-5 mean thread CPU time of one links() call, ms, cycling through placements."""
    best = np.inf
    for _ in range(5):
        start = time.thread_time()
        for k in range(repeats):
            links(placements[k % len(placements)], RANGE, RADIUS)
        best = min(best, (time.thread_time() - start) / repeats)
    return best * 1e3


def main() -> None:
    rng = np.random.default_rng(0)
    for n in (100, 400, 1600, 10000):
        order = rng.permutation(n)
        placements = [hex_lattice(n, rng)[order] for _ in range(8)]
        receiver, _ = links(placements[0], RANGE, RADIUS)
        per_call = ms_per_call(placements, max(8, 40000 // n))
        per_robot = per_call / n * 1e6
        print(f"n={n:5d}  links={len(receiver):6d}  {per_call:.3f} ms/call  {per_robot:.0f} ns/r")


if __name__ == "__main__":
    main()
