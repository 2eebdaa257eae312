"""An ideal kinematic world: the same robots and radio without contact physics.

Each tick every disc moves exactly by its applied motion, x <- x + v dt, theta <- theta +
omega dt; discs pass through each other. It is the second world implementation behind the
same topics (`ros2 run swarm_world ideal_world`), proof that robot nodes and the evaluator
depend only on the topic contract, not on pymunk.
"""

from __future__ import annotations

import numpy as np


class KinematicDiscs:
    """Drop-in for physics.DiscPhysics: arrays indexed by live disc, in creation order."""

    def __init__(self, positions: np.ndarray, headings: np.ndarray, radius: float) -> None:
        self.positions = np.array(positions, dtype=float)
        self.angles = np.array(headings, dtype=float)
        self.velocity = np.zeros_like(self.positions)
        self.omega = np.zeros(len(self.positions))
        self.radius = radius

    def __len__(self) -> int:
        return len(self.positions)

    def set_velocities(self, velocity: np.ndarray, omega: np.ndarray) -> None:
        """velocity (n, 2) m/s world frame, omega (n,) rad/s, applied from this step on."""
        self.velocity = np.array(velocity, dtype=float)
        self.omega = np.array(omega, dtype=float)

    def step(self, dt: float) -> None:
        self.positions += self.velocity * dt
        self.angles += self.omega * dt

    def state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """positions (n, 2), angles (n,), velocities (n, 2), turn rates (n,)."""
        return self.positions.copy(), self.angles.copy(), self.velocity.copy(), self.omega.copy()

    def remove(self, indices: np.ndarray) -> None:
        keep = np.ones(len(self), bool)
        keep[indices] = False
        for name in ("positions", "angles", "velocity", "omega"):
            setattr(self, name, getattr(self, name)[keep])
