"""Starting and stopping the system's real processes in tests."""

from __future__ import annotations

import os
import subprocess
import time
from pathlib import Path


def ros_env(domain: int) -> dict[str, str]:
    return {**os.environ, "ROS_DOMAIN_ID": str(domain)}


def start(name: str, argv: list[str], log_dir: Path, env: dict[str, str]) -> subprocess.Popen:
    """Start one executable, its output in log_dir/<name>.log."""
    return subprocess.Popen(
        argv,
        stdout=(log_dir / f"{name}.log").open("w"),
        stderr=subprocess.STDOUT,
        env=env,
        stdin=subprocess.DEVNULL,
    )


def stop(procs: list[subprocess.Popen]) -> None:
    """Terminate whatever still runs."""
    for proc in procs:
        if proc.poll() is None:
            proc.terminate()
    for proc in procs:
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


def wait_for_line(log: Path, needle: str, timeout: float) -> None:
    """Block until `needle` appears in the log file."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if log.exists() and needle in log.read_text():
            return
        time.sleep(0.2)
    raise AssertionError(f"{needle!r} not in {log} within {timeout} s:\n{log.read_text()[-2000:]}")
