"""Real-time factor and memory of a distributed run (`swarm-launch`).

    python bench/bench_launch.py --robots 400 --processes 2 --max-time 30
    python bench/bench_launch.py --robots 100 --mode per_robot --max-time 600

Runs swarm-launch, samples the resident memory of it and all its child processes every
0.5 s, and prints simulated seconds per wall second (lockstep runs as fast as it can), the
peak total RSS, the load average before the run, and how many answers the world counted as
lost (a lockstep tick whose answers did not arrive within step_timeout). Run with env.sh
sourced.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil


def total_rss(root: psutil.Process) -> int:
    """Bytes resident in `root` and all its descendants."""
    total = 0
    for proc in [root, *root.children(recursive=True)]:
        try:
            total += proc.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robots", type=int, default=400)
    ap.add_argument("--leaders", type=int, default=5)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--mode", default="batch", choices=("batch", "per_robot"))
    ap.add_argument("--max-time", type=float, default=30.0)
    ap.add_argument("--strategy", default="all")
    ap.add_argument("--set", action="append", default=[], help="passed to swarm-launch")
    args = ap.parse_args()
    log_dir = tempfile.mkdtemp(prefix="bench-launch-")
    argv = [
        "swarm-launch",
        "--robots",
        str(args.robots),
        "--leaders",
        str(args.leaders),
        "--processes",
        str(args.processes),
        "--mode",
        args.mode,
        "--max-time",
        str(args.max_time),
        "--strategy",
        args.strategy,
        "--log-dir",
        log_dir,
        *(f for item in args.set for f in ("--set", item)),
    ]
    load = os.getloadavg()[0]
    started = time.monotonic()
    launcher = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    root, peak = psutil.Process(launcher.pid), 0
    while launcher.poll() is None:
        peak = max(peak, total_rss(root))
        time.sleep(0.5)
    wall = time.monotonic() - started
    out = launcher.stdout.read().strip().splitlines()
    if launcher.returncode != 0 or not out:
        print(f"swarm-launch failed ({launcher.returncode}); logs in {log_dir}", file=sys.stderr)
        return 1
    result = json.loads(out[-1])
    sim = result["steps"] / 60.0
    lost = re.findall(r"(\d+) answers lost", (Path(log_dir) / "world.log").read_text())
    print(
        json.dumps(
            {
                "robots": args.robots,
                "mode": args.mode,
                "processes": args.processes,
                "sim_s": round(sim, 2),
                "run_wall_s": round(result["wall_s"], 2),
                "real_time_factor": round(sim / result["wall_s"], 3),
                "total_wall_s_with_startup": round(wall, 2),
                "peak_rss_mb": round(peak / 2**20, 1),
                "answers_lost": int(lost[-1]) if lost else None,
                "load_before": round(load, 2),
                "disconnected": result["disconnected"],
                "logs": log_dir,
            }
        )
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
