"""`swarm-sim`: run trials headless and print one JSON object per trial.

Progress (trial, simulated time, live robots) goes to stderr every 10 s of wall time; Ctrl-C
stops at the end of the current tick, after the trials already printed (exit code 130). The
signal only sets a flag that the tick hook reads: a KeyboardInterrupt raised inside a compiled
kernel would surface as numba's SystemError instead.
"""

from __future__ import annotations

import json
import signal
import sys
import time
from dataclasses import asdict

from swarm_eval.config import ArgumentParser, add_trial_arguments, load_trial, trial_overrides
from swarm_eval.experiments.engine import Trial
from swarm_robot.ros_params import interrupted
from swarm_robot.schema import INT64, ConfigError

PROGRESS_PERIOD = 10.0  # s of wall time between progress lines


def parser() -> ArgumentParser:
    ap = ArgumentParser(prog="swarm-sim", description=__doc__)
    ap.add_argument("--config", help="trial YAML (Scenario keys, optional controller: mapping)")
    add_trial_arguments(ap)
    ap.add_argument("--trials", type=int, default=1, help="run seeds seed .. seed + trials - 1")
    return ap


class Progress:
    """on_tick hook: a line on stderr every PROGRESS_PERIOD s; KeyboardInterrupt at the first
    tick after a SIGINT (`interrupt`)."""

    interrupted = False

    def __init__(self, trial: int, trials: int) -> None:
        self.label = f"trial {trial + 1}/{trials}"
        self.next = time.monotonic() + PROGRESS_PERIOD

    @classmethod
    def interrupt(cls, signum: int, frame: object) -> None:
        """SIGINT handler: note it; the next tick stops the run."""
        cls.interrupted = True

    def __call__(self, trial: Trial) -> None:
        if Progress.interrupted:
            raise KeyboardInterrupt
        if time.monotonic() < self.next:
            return
        self.next += PROGRESS_PERIOD
        print(
            f"swarm-sim: {self.label}, t = {trial.world.time:.1f} of "
            f"{trial.scenario.max_time:g} s sim, {len(trial.world.ids)} robots alive",
            file=sys.stderr,
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        if args.trials < 1:
            raise ConfigError("--trials", f"{args.trials} not allowed; must be an integer >= 1")
        scenario, params = load_trial(args.config, **trial_overrides(args))
        if scenario.seed + args.trials - 1 > INT64[1]:
            raise ConfigError("--trials", f"seed + trials - 1 must be <= {INT64[1]}")
    except ConfigError as error:
        print(f"swarm-sim: {error}", file=sys.stderr)
        return 2
    # Ctrl-C even when started with SIGINT ignored (e.g. in the background of a script).
    signal.signal(signal.SIGINT, Progress.interrupt)
    try:
        for k in range(args.trials):
            trial = Trial(scenario.replace(seed=scenario.seed + k), params)
            print(json.dumps(asdict(trial.run(on_tick=Progress(k, args.trials)))), flush=True)
    except (KeyboardInterrupt, SystemError) as error:
        if not interrupted(error):
            raise
        print(f"swarm-sim: interrupted in trial {k + 1} of {args.trials}", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
