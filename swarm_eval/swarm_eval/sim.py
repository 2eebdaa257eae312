"""`swarm-sim`: run trials headless and print one JSON object per trial."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict

from swarm_eval.config import add_trial_arguments, load_trial, trial_overrides
from swarm_eval.engine import Trial
from swarm_world.scenario import ConfigError


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="swarm-sim", description=__doc__)
    ap.add_argument("--config", help="trial YAML (Scenario keys, optional controller: mapping)")
    add_trial_arguments(ap)
    ap.add_argument("--trials", type=int, default=1, help="run seeds seed .. seed + trials - 1")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        scenario, params = load_trial(args.config, **trial_overrides(args))
    except ConfigError as error:
        print(f"swarm-sim: {error}", file=sys.stderr)
        return 2
    for k in range(args.trials):
        trial = Trial(scenario.replace(seed=scenario.seed + k), params)
        print(json.dumps(asdict(trial.run())), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
