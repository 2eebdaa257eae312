"""Per-robot mode at speed, through swarm-launch: a node per robot in real time and lockstep.

The world of a real-time run that falls behind its schedule must still hear its robots: it
used to wait for answers only until the tick's deadline, which it had already passed, so 60
per-robot nodes in 2 processes lost 57 of 60 robots to process_lost (20 robots worked).
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(300)


def launch(tmp_path: Path, domain: int, *args: str) -> tuple[dict, str]:
    """swarm-launch to its end: the result it printed and the world's log."""
    log_dir = tmp_path / "logs"
    done = subprocess.run(
        ["swarm-launch", "--log-dir", str(log_dir), "--domain-id", str(domain), *args],
        capture_output=True,
        text=True,
        timeout=240,
        stdin=subprocess.DEVNULL,
    )
    world = (log_dir / "world.log").read_text()
    assert done.returncode == 0, done.stderr + world[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1]), world


def test_sixty_per_robot_nodes_in_real_time_keep_every_robot(tmp_path, ros_domain_id):
    result, world = launch(
        tmp_path,
        ros_domain_id,
        "--robots",
        "60",
        "--leaders",
        "3",
        "--processes",
        "2",
        "--mode",
        "per_robot",
        "--realtime",
        "--max-time",
        "10",
    )
    assert "process_lost" not in world
    assert result["alive"] == 60 and result["steps"] == 600
    late = int(re.search(r"(\d+) answers late", world)[1])
    assert late < 0.5 * 600 * 60, "most commands must arrive in their own tick"
