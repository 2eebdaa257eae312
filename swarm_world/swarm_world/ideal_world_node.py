"""`ros2 run swarm_world ideal_world`: the world node with ideal kinematics instead of pymunk."""

from __future__ import annotations

import sys

from swarm_world.ideal import KinematicDiscs
from swarm_world.world_node import main as world_main


def main(argv: list[str] | None = None) -> int:
    return world_main(argv, physics=KinematicDiscs)


if __name__ == "__main__":
    sys.exit(main())
