"""`swarm-render`: pictures of a swarm, from a recorded bag or from the headless engine.

    swarm-render BAG [--times 10,30,60] [--out DIR] [--gif | --mp4] [--fps 15] [--every N]
    swarm-render --comparison OUT [--strategies base,leader,all] [--robots 400] [--leaders 5]
                 [--times 10,20,40,70] [--seed 0]

From a bag (recorded by `recorder`): a PNG snapshot per requested sim time (the nearest
recorded tick; default: first, middle and last tick) and an animation of the run, a GIF or an
MP4 (H.264, with the ffmpeg that imageio-ffmpeg ships), using every N-th tick (default: at
most 150 frames), written to `--out` (default BAG_render/ next to the bag). The run ends at
the disconnection report: its last frame shows the leaders' Steiner tree (the evaluation's
yardstick) and is held for a second.

`--comparison OUT` runs strategies (default the paper's base, leader and all) on the same
scenario in the headless engine and draws them side by side at the given sim times: OUT.png
and OUT.pdf.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_eval.pictures.comparison import COMPARISON_TIMES, PAPER_STRATEGIES, comparison_figure
from swarm_eval.pictures.drawing import animation_frames, frame_images, write_snapshots
from swarm_eval.pictures.recorded import Run, read_run
from swarm_eval.pictures.video import write_gif, write_mp4
from swarm_robot.params import STRATEGIES


def write_animation(run: Run, out: Path, fps: int, every: int | None, mp4: bool) -> Path:
    """The run as a GIF (or MP4) in `out`, every `every`-th tick, the last frame held."""
    path = out / f"{run.name}.{'mp4' if mp4 else 'gif'}"
    images = frame_images(run, animation_frames(len(run.frames), every))
    (write_mp4 if mp4 else write_gif)(images, path, fps)
    return path


def render_bag(
    bag: Path,
    out: Path | None = None,
    times: list[float] | None = None,
    fps: int = 15,
    every: int | None = None,
    mp4: bool = False,
) -> list[Path]:
    """Snapshots at the sim times (s) and the animation of a recorded run; returns the
    written files, the animation last."""
    run = read_run(bag)
    out = out or bag.parent / f"{bag.name}_render"
    out.mkdir(parents=True, exist_ok=True)
    last = len(run.frames) - 1
    frames = sorted(set(run.nearest_frames(times))) if times else sorted({0, last // 2, last})
    return [*write_snapshots(run, frames, out), write_animation(run, out, fps, every, mp4)]


def _times(text: str) -> list[float]:
    try:
        values = [float(t) for t in text.split(",") if t.strip()]
    except ValueError as error:
        raise argparse.ArgumentTypeError(f"not a list of times: {text!r}") from error
    if not values or min(values) < 0:
        raise argparse.ArgumentTypeError("times must be >= 0 s, e.g. 10,30,60")
    return values


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {value}")
    return value


def _strategies(text: str) -> tuple[str, ...]:
    names = tuple(name.strip() for name in text.split(",") if name.strip())
    unknown = [name for name in names if name not in STRATEGIES]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown strategy {', '.join(unknown) or '(none)'}; one of {', '.join(STRATEGIES)}"
        )
    return names


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
    """The command line of `swarm-render`; exactly one of BAG and --comparison."""
    parser = argparse.ArgumentParser(
        prog="swarm-render",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("bag", nargs="?", type=Path, help="rosbag2 bag directory")
    parser.add_argument(
        "--comparison",
        type=Path,
        metavar="OUT",
        help="instead of a bag: strategies side by side -> OUT.png, OUT.pdf",
    )
    parser.add_argument(
        "--strategies",
        type=_strategies,
        default=PAPER_STRATEGIES,
        help="comparison: strategies, comma separated (default base,leader,all)",
    )
    parser.add_argument("--times", type=_times, help="sim times (s), comma separated")
    parser.add_argument("--out", type=Path, help="output directory (default BAG_render)")
    kind = parser.add_mutually_exclusive_group()
    kind.add_argument("--gif", action="store_true", help="animation as GIF (default)")
    kind.add_argument("--mp4", action="store_true", help="animation as MP4 (H.264)")
    parser.add_argument("--fps", type=_positive, default=15, help="animation frames per second")
    parser.add_argument("--every", type=_positive, help="animate every N-th recorded tick")
    parser.add_argument("--robots", type=_positive, default=400, help="comparison: robots")
    parser.add_argument("--leaders", type=_positive, default=5, help="comparison: leaders")
    parser.add_argument("--seed", type=int, default=0, help="comparison: random seed")
    args = parser.parse_args(argv)
    if (args.bag is None) == (args.comparison is None):
        parser.error("give either a BAG or --comparison OUT")
    return args


def main(argv: list[str] | None = None) -> int:
    """Run `swarm-render`; prints the written files, exit code 1 on an error, 2 on bad usage."""
    args = parse_arguments(argv)
    try:
        if args.comparison is not None:
            times = tuple(args.times or COMPARISON_TIMES)
            paths = comparison_figure(
                args.comparison, args.robots, args.leaders, times, args.seed, args.strategies
            )
        else:
            paths = render_bag(args.bag, args.out, args.times, args.fps, args.every, args.mp4)
    except (OSError, RuntimeError, ValueError) as error:
        print(f"swarm-render: {error}", file=sys.stderr)
        return 1
    for path in paths:
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
