"""Benchmark radio.links on jittered hexagonal lattices (spacing 0.6 m) of 100/400/1600 robots.

Run: .venv/bin/python bench/bench_radio.py
"""

import time

import numpy as np

from swarm_world.radio import links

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


def ms_per_call(positions: np.ndarray, repeats: int) -> float:
    """Best-of-5 mean wall time of one links() call, ms."""
    best = np.inf
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(repeats):
            links(positions, RANGE, RADIUS)
        best = min(best, (time.perf_counter() - start) / repeats)
    return best * 1e3


def main() -> None:
    rng = np.random.default_rng(0)
    for n in (100, 400, 1600):
        pos = hex_lattice(n, rng)
        receiver, _ = links(pos, RANGE, RADIUS)
        print(f"n={n:5d}  links={len(receiver):6d}  {ms_per_call(pos, 200):.3f} ms/call")


if __name__ == "__main__":
    main()
