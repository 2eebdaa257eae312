"""Fingerprint of headless runs, to show that a speed-up keeps the results bit for bit.

For each case (every strategy; `all` also with failures and with sensing noise and message
loss) a trial runs `--ticks` ticks, and every tick's live ids, positions, headings, commands
and broadcasts are hashed (SHA-256 of their bytes) into one digest per case. Run it before
and after a change: equal digests mean the same bits on this machine.

Run: .venv/bin/python tools/trace_digest.py [--robots 200] [--ticks 400] [--out FILE]
"""

from __future__ import annotations

import argparse
import hashlib
from dataclasses import fields
from pathlib import Path

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial

CASES: dict[str, dict[str, object]] = {
    "base": {"strategy": "base"},
    "leader": {"strategy": "leader"},
    "all": {"strategy": "all"},
    "stretch": {"strategy": "stretch"},
    "all-failures": {"strategy": "all", "failure_rate": 0.05},
    "all-noise-loss": {
        "strategy": "all",
        "bearing_noise": 0.05,
        "distance_noise": 0.05,
        "heading_noise": 0.05,
        "message_loss": 0.1,
    },
}


def digest(case: dict[str, object], robots: int, ticks: int, seed: int) -> str:
    """SHA-256 over every tick's world state, commands and broadcasts of one trial."""
    scenario, params = load_trial(None, robots=robots, leaders=5, seed=seed, max_time=600, **case)
    trial = Trial(scenario, params)
    sha = hashlib.sha256()
    world = trial.world
    step = world.step

    def hashed_step(commands):  # noqa: ANN001, ANN202 (wraps World.step)
        sha.update(commands.tobytes())
        return step(commands)

    world.step = hashed_step
    for _ in range(ticks):
        if trial.step() is not None:
            sha.update(b"disconnected")
            break
        for value in (world.ids, world.positions, world.headings):
            sha.update(value.tobytes())
        for field in fields(trial.broadcasts):
            sha.update(getattr(trial.broadcasts, field.name).tobytes())
    sha.update(str(trial.tick).encode())
    return sha.hexdigest()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", type=int, default=200)
    parser.add_argument("--ticks", type=int, default=400)
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", type=Path, help="also write the digests to this file")
    args = parser.parse_args()
    lines = [
        f"{name:16s} {digest(case, args.robots, args.ticks, args.seed)}"
        for name, case in CASES.items()
    ]
    print("\n".join(lines))
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
