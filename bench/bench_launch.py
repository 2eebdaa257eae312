"""Real-time factor and memory of a distributed run (`swarm-launch`).

    python bench/bench_launch.py --robots 400 --processes 2 --max-time 30
    python bench/bench_launch.py --sizes 20,100,400 --mode per_robot --max-time 10

Runs swarm-launch (once per size), samples the resident memory and CPU time of it and all
its child processes every 0.2 s, and prints one JSON row per run: simulated seconds per wall
second (lockstep runs as fast as it can; --realtime ticks at 60 Hz of wall time), the views
and commands carried per wall second (one per robot and tick each in per_robot mode, one per
process in batch mode), each process's CPU ms per tick while the world ticked (which, unlike
the real-time factor, holds when other work shares the cores), the peak total RSS, the load
average before the run, and how many answers the world counted as lost (a lockstep tick
whose answers did not arrive within step_timeout) or late (real time: not there by the end
of their tick). Run with env.sh sourced.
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


def sample(root: psutil.Process) -> tuple[int, dict[int, tuple[str, float]]]:
    """(bytes resident in `root` and all its descendants, each one's name (its executable,
    or a robots process's node name) and CPU seconds so far, by pid)."""
    total, cpu = 0, {}
    for proc in [root, *root.children(recursive=True)]:
        try:
            with proc.oneshot():
                total += proc.memory_info().rss
                times = proc.cpu_times()
                argv = proc.cmdline()
        except psutil.NoSuchProcess:
            continue
        node = [a.split(":=")[1] for a in argv if a.startswith("__node:=")]
        name = node[0] if node else Path(argv[1] if len(argv) > 1 else argv[0]).name
        cpu[proc.pid] = (name, times.user + times.system)
    return total, cpu


def cpu_per_tick(
    samples: list[tuple[float, dict[int, tuple[str, float]]]], started: float, steps: int
) -> dict[str, float]:
    """CPU ms per tick of each process while the world ticked: its last sampled CPU time less
    that of the last sample before `started` (wall s, the world's "running" log line)."""
    before: dict[int, float] = {}
    last: dict[int, tuple[str, float]] = {}
    for when, cpu in samples:
        for pid, (name, seconds) in cpu.items():
            if when < started:
                before[pid] = seconds
            last[pid] = (name, seconds)
    return {
        name: round(1e3 * (seconds - before.get(pid, 0.0)) / max(steps, 1), 2)
        for pid, (name, seconds) in last.items()
    }


def running_since(world_log: str) -> float:
    """Wall time (s since the epoch) of the world's "running" line, or inf."""
    found = re.search(r"\[(\d+\.\d+)\] \[world\]: all robots hosted; running", world_log)
    return float(found[1]) if found else float("inf")


def run(args: argparse.Namespace, robots: int) -> dict:
    """One swarm-launch run of `robots` robots: its figures, or the error."""
    log_dir = tempfile.mkdtemp(prefix="bench-launch-")
    argv = [
        "swarm-launch",
        "--robots",
        str(robots),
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
        *(["--realtime"] if args.realtime else []),
        *(f for item in args.set for f in ("--set", item)),
    ]
    load = os.getloadavg()[0]
    started = time.monotonic()
    launcher = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    root, peak, samples = psutil.Process(launcher.pid), 0, []
    while launcher.poll() is None:
        rss, cpu = sample(root)
        peak = max(peak, rss)
        samples.append((time.time(), cpu))
        time.sleep(0.2)
    wall = time.monotonic() - started
    out = launcher.stdout.read().strip().splitlines()
    if launcher.returncode != 0 or not out:
        return {
            "robots": robots,
            "error": f"swarm-launch exit {launcher.returncode}",
            "logs": log_dir,
        }
    result = json.loads(out[-1])
    sim = result["steps"] / 60.0
    world = (Path(log_dir) / "world.log").read_text()
    lost = re.findall(r"(\d+) answers lost", world)
    late = re.findall(r"(\d+) answers late", world)
    senders = robots if args.mode == "per_robot" else args.processes
    return {
        "robots": robots,
        "mode": args.mode + (" realtime" if args.realtime else ""),
        "processes": args.processes,
        "sim_s": round(sim, 2),
        "run_wall_s": round(result["wall_s"], 2),
        "real_time_factor": round(sim / result["wall_s"], 3),
        "views_and_commands_per_s": round(2 * senders * result["steps"] / result["wall_s"]),
        "total_wall_s_with_startup": round(wall, 2),
        "peak_rss_mb": round(peak / 2**20, 1),
        "answers_lost": int(lost[-1]) if lost else None,
        "answers_late": int(late[-1]) if late else None,
        "load_before": round(load, 2),
        "cpu_ms_per_tick": cpu_per_tick(samples, running_since(world), result["steps"]),
        "disconnected": result["disconnected"],
        "logs": log_dir,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--robots", type=int, default=400)
    ap.add_argument("--sizes", help="comma-separated robot counts, one run and row each")
    ap.add_argument("--leaders", type=int, default=5)
    ap.add_argument("--processes", type=int, default=2)
    ap.add_argument("--mode", default="batch", choices=("batch", "per_robot"))
    ap.add_argument("--realtime", action="store_true", help="the world ticks at 60 Hz wall time")
    ap.add_argument("--max-time", type=float, default=30.0)
    ap.add_argument("--strategy", default="all")
    ap.add_argument("--set", action="append", default=[], help="passed to swarm-launch")
    args = ap.parse_args()
    sizes = [int(n) for n in args.sizes.split(",")] if args.sizes else [args.robots]
    failed = False
    for robots in sizes:
        row = run(args, robots)
        failed |= "error" in row
        print(json.dumps(row), flush=True)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
