"""`swarm-render`: pictures of a swarm, from a recorded bag or from the headless engine.

    swarm-render BAG [--times 10,30,60] [--out DIR] [--gif | --mp4] [--fps 15] [--every N]
    swarm-render --comparison OUT [--robots 400] [--leaders 5] [--times 10,20,40,70] [--seed 0]

From a bag (recorded by `recorder`), read with the independent `rosbags` reader (message types
from the definitions stored in the bag): a PNG snapshot per requested sim time (the nearest
recorded tick; default: first, middle and last tick) and an animation of the run, a GIF, or an
MP4 when ffmpeg is installed, using every N-th tick (default: at most 150 frames), written to
`--out` (default BAG_render/ next to the bag). The run ends at the disconnection report: its
last frame shows the leaders' Steiner tree (the evaluation's yardstick) and is held for a
second.

`--comparison OUT` runs the three strategies base, leader and all on the same scenario in the
headless engine (in parallel processes) and draws them side by side at the given sim times,
like the paper's comparison figure: OUT.png and OUT.pdf. A strategy that has disconnected by a
time shows its last frame, marked 'disconnected at T'.

Every frame is drawn by `draw_swarm`: robots as discs to scale, radio links (the world's radio
model, swarm_world.radio.links), boundary robots and leaders (star) in their own colours,
failed robots as crosses where they were last seen, the Steiner tree of the leaders at the
disconnection, the sim time in the corner, axes in metres, equal aspect, a legend.
"""

from __future__ import annotations

import argparse
import math
import shutil
import subprocess
import sys
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from functools import cached_property
from itertools import chain
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from PIL import Image
from rosbags.highlevel import AnyReader

from swarm_eval.config import load_trial
from swarm_eval.engine import Trial
from swarm_eval.steiner import SteinerTree, steiner_tree
from swarm_robot import topics
from swarm_world.radio import links as radio_links

ROBOT = "#56B4E9"
BOUNDARY = "#E69F00"
LEADER = "#D55E00"
EDGE = "#B0B0B0"
FAILED = "#000000"
STEINER = "#CC79A7"
"""Okabe-Ito colours (colour-blind safe) of the picture's elements."""
LINK_WIDTH = 0.5  # pt
DENSE_LINKS = 1500  # more links than this are drawn at half the width
STRATEGIES = {"base": "Base", "leader": "Leader", "all": "All"}

SNAPSHOT_SIZE = (9.0, 7.0)  # inches
SNAPSHOT_DPI = 120  # -> 1080 x 840 px
ANIMATION_SIZE = (8.0, 6.0)
ANIMATION_DPI = 100  # -> 800 x 600 px
PANEL_SIZE = 3.2  # inches per comparison panel
MAX_FRAMES = 150
HOLD = 1.0  # s the last frame of an animation stays
MARGIN = 0.5  # m around the swarm
COMPARISON_TIMES = (10.0, 20.0, 40.0, 70.0)

Steiner = tuple[np.ndarray, SteinerTree]
"""Terminals (L, 2) and their Steiner tree (edges index [terminals; steiner points])."""


# --- one frame -------------------------------------------------------------------------


def _legend_handles(failed: bool, steiner: bool, steiner_length: float | None) -> list[Line2D]:
    def dot(colour: str, label: str, marker: str = "o", size: float = 7.0) -> Line2D:
        return Line2D(
            [], [], ls="", marker=marker, ms=size, mfc=colour, mec="#303030", mew=0.5, label=label
        )

    handles = [
        dot(ROBOT, "robot"),
        dot(BOUNDARY, "boundary robot"),
        dot(LEADER, "leader", "*", 12.0),
        Line2D([], [], color=EDGE, lw=1.0, label="radio link"),
    ]
    if failed:
        handles.append(
            Line2D([], [], ls="", marker="x", ms=7, mec=FAILED, mew=1.5, label="failed robot")
        )
    if steiner:
        length = "" if steiner_length is None else f" ({steiner_length:.1f} m)"
        label = f"Steiner tree of\nthe leaders{length}"
        handles.append(Line2D([], [], color=STEINER, lw=2.5, label=label))
    return handles


def _draw_steiner(ax: Axes, steiner: Steiner) -> None:
    terminals, tree = steiner
    nodes = np.vstack([np.asarray(terminals, float).reshape(-1, 2), tree.steiner_points])
    ax.add_collection(
        LineCollection(nodes[tree.edges], colors=STEINER, linewidths=2.5, alpha=0.9, zorder=5)
    )
    if len(tree.steiner_points):
        points = tree.steiner_points
        ax.scatter(points[:, 0], points[:, 1], s=28, marker="D", c="white", ec=STEINER, zorder=6)


def draw_swarm(
    ax: Axes,
    positions: np.ndarray,
    links: tuple[np.ndarray, np.ndarray],
    leader_mask: np.ndarray,
    boundary_mask: np.ndarray,
    failed_positions: np.ndarray,
    steiner: Steiner | None = None,
    time: float | None = None,
    radius: float = 0.05,
    legend: bool = True,
) -> None:
    """Draw one swarm state on `ax` (world frame, m).

    positions (n, 2); links (receiver, sender) index pairs into positions, as
    swarm_world.radio.links returns them (each undirected link once or twice); leader_mask and
    boundary_mask (n,) bool; failed_positions (k, 2) where failed robots were last seen;
    steiner (terminals, tree) or None; time: sim time (s) for the corner label; radius: robot
    body radius (m); legend: draw the legend to the right of the axes.
    """
    positions = np.asarray(positions, float).reshape(-1, 2)
    failed = np.asarray(failed_positions, float).reshape(-1, 2)
    leader_mask = np.asarray(leader_mask, bool)
    receiver, sender = (np.asarray(a, int) for a in links)
    once = receiver < sender
    segments = np.stack([positions[receiver[once]], positions[sender[once]]], axis=1)
    width = LINK_WIDTH if len(segments) <= DENSE_LINKS else LINK_WIDTH / 2
    ax.add_collection(LineCollection(segments, colors=EDGE, linewidths=width, zorder=1))
    colours = np.where(np.asarray(boundary_mask, bool), BOUNDARY, ROBOT).astype(object)
    colours[leader_mask] = LEADER
    diameter = np.full(len(positions), 2.0 * radius)
    ax.add_collection(
        EllipseCollection(
            diameter,
            diameter,
            0.0,
            units="xy",
            offsets=positions,
            offset_transform=ax.transData,
            facecolors=list(colours),
            edgecolors=list(colours),  # an outline keeps small discs visible
            linewidths=0.6,
            zorder=2,
        )
    )
    leaders = positions[leader_mask]
    ax.scatter(
        leaders[:, 0], leaders[:, 1], s=160, marker="*", c=LEADER, ec="#202020", lw=0.6, zorder=7
    )
    if len(failed):
        ax.scatter(failed[:, 0], failed[:, 1], s=30, marker="x", c=FAILED, lw=1.3, zorder=3)
    if steiner is not None:
        _draw_steiner(ax, steiner)
    if time is not None:
        ax.text(
            0.02,
            0.98,
            f"t = {time:.2f} s",
            transform=ax.transAxes,
            ha="left",
            va="top",
            bbox={"boxstyle": "round", "fc": "white", "ec": "0.7", "alpha": 0.8},
            zorder=8,
        )
    everything = np.vstack([positions, failed]) if len(failed) else positions
    ax.update_datalim(np.vstack([everything - radius, everything + radius]))
    ax.margins(0.06)  # room for the leaders' stars
    ax.autoscale_view()
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    if legend:
        ax.legend(
            handles=_legend_handles(
                len(failed) > 0, steiner is not None, steiner[1].length if steiner else None
            ),
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
            frameon=False,
        )


# --- swarm states --------------------------------------------------------------------


@dataclass
class Snapshot:
    """One swarm state ready to draw."""

    tick: int
    time: float
    positions: np.ndarray  # (n, 2) m
    leader_mask: np.ndarray  # (n,) bool
    boundary_mask: np.ndarray  # (n,) bool
    failed_positions: np.ndarray  # (k, 2) m
    steiner: Steiner | None = None
    note: str = ""  # e.g. "disconnected at 16.4 s"


def draw_snapshot(
    ax: Axes,
    shot: Snapshot,
    radio_range: float,
    radius: float,
    legend: bool = True,
    show_time: bool = True,
) -> None:
    """draw_swarm of a Snapshot, its links recomputed with the world's radio model."""
    draw_swarm(
        ax,
        shot.positions,
        radio_links(shot.positions, radio_range, radius),
        shot.leader_mask,
        shot.boundary_mask,
        shot.failed_positions,
        steiner=shot.steiner,
        time=shot.time if show_time else None,
        radius=radius,
        legend=legend,
    )


def leader_steiner(leader_positions: np.ndarray) -> Steiner:
    terminals = np.asarray(leader_positions, float).reshape(-1, 2)
    return terminals, steiner_tree(terminals)


# --- a recorded run ------------------------------------------------------------------


@dataclass
class Run:
    """The ground truth, failures and disconnection report of a bag, in tick order."""

    name: str
    ticks: np.ndarray  # (F,)
    times: np.ndarray  # (F,) s
    ids: list[np.ndarray]
    positions: list[np.ndarray]
    boundary: list[np.ndarray]
    leader_ids: np.ndarray
    robots: int
    radio_range: float
    robot_radius: float
    failures: list[tuple[int, np.ndarray]] = field(default_factory=list)
    report: Any = None  # the DisconnectionReport, if recorded

    def failed_positions(self, tick: int) -> np.ndarray:
        """(k, 2) last seen positions of the robots failed at or before `tick`."""
        seen = []
        for when, ids in self.failures:
            if when <= tick:
                last = int(np.searchsorted(self.ticks, when, side="right")) - 1
                seen += [self._last_position(int(robot), last) for robot in ids]
        return np.array([p for p in seen if p is not None], float).reshape(-1, 2)

    def _last_position(self, robot: int, frame: int) -> np.ndarray | None:
        """Where `robot` was in the latest frame <= `frame` that holds it (None: never seen)."""
        for k in range(frame, -1, -1):
            row = np.searchsorted(self.ids[k], robot)
            if row < len(self.ids[k]) and self.ids[k][row] == robot:
                return self.positions[k][row]
        return None

    def snapshot(self, frame: int) -> Snapshot:
        tick = int(self.ticks[frame])
        report = self.report
        final = report is not None and frame == len(self.ticks) - 1
        steiner = None
        note = ""
        if final:
            steiner = leader_steiner([(p.x, p.y) for p in report.leader_positions])
            state = "disconnected" if report.disconnected else "still connected"
            note = f"{state} at {report.time:.2f} s"
        return Snapshot(
            tick=tick,
            time=float(self.times[frame]),
            positions=self.positions[frame],
            leader_mask=np.isin(self.ids[frame], self.leader_ids),
            boundary_mask=self.boundary[frame],
            failed_positions=self.failed_positions(tick),
            steiner=steiner,
            note=note,
        )

    @cached_property
    def limits(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Axis limits holding every frame."""
        every = np.vstack(self.positions)
        low, high = every.min(axis=0) - MARGIN, every.max(axis=0) + MARGIN
        return (low[0], high[0]), (low[1], high[1])


def read_run(bag: Path) -> Run:
    """Ground truth, failures and the report from a rosbag2 bag, with rosbags' reader.

    Frames after the disconnection report's tick (the world stops a moment later) are left
    out, so the last frame is the evaluated one.
    """
    truths, failures, reports = [], [], []
    wanted = {topics.GROUND_TRUTH: truths, topics.FAILURES: failures, topics.DISCONNECTION: reports}
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        for connection, _, raw in reader.messages(connections=connections):
            wanted[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    report = reports[-1] if reports else None
    truths.sort(key=lambda m: m.tick)
    if report is not None:
        truths = [m for m in truths if m.tick <= report.tick]
    if not truths:
        raise ValueError(f"{bag}: no {topics.GROUND_TRUTH} messages (up to the report)")
    first = truths[0]
    return Run(
        name=bag.name,
        ticks=np.array([m.tick for m in truths], np.int64),
        times=np.array([m.time for m in truths]),
        ids=[np.asarray(m.ids, np.int64) for m in truths],
        positions=[np.column_stack((m.x, m.y)) for m in truths],
        boundary=[np.asarray(m.boundary, bool) for m in truths],
        leader_ids=np.asarray(first.leader_ids, np.int64),
        robots=int(first.robots),
        radio_range=float(first.radio_range),
        robot_radius=float(first.robot_radius),
        failures=[(int(m.tick), np.asarray(m.ids, np.int64)) for m in failures],
        report=report,
    )


def _title(run: Run) -> str:
    strategy = f", strategy {run.report.strategy}" if run.report is not None else ""
    return f"{run.name}: {run.robots} robots, {len(run.leader_ids)} leaders{strategy}"


def _draw_run_frame(ax: Axes, run: Run, frame: int) -> None:
    shot = run.snapshot(frame)
    draw_snapshot(ax, shot, run.radio_range, run.robot_radius)
    (x0, x1), (y0, y1) = run.limits
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(_title(run) + (f"\n{shot.note}" if shot.note else ""))


def nearest_frames(run: Run, times: list[float]) -> list[int]:
    """Index of the recorded tick nearest to each sim time (clamped to the run)."""
    return [int(np.abs(run.times - t).argmin()) for t in times]


def write_snapshots(run: Run, frames: list[int], out: Path) -> list[Path]:
    """One PNG per frame; returns the paths."""
    paths = []
    for frame in frames:
        fig = Figure(figsize=SNAPSHOT_SIZE, dpi=SNAPSHOT_DPI, layout="constrained")
        _draw_run_frame(fig.add_subplot(), run, frame)
        path = out / f"{run.name}_t{run.times[frame]:07.2f}s.png"
        fig.savefig(path)
        paths.append(path)
    return paths


def _animation_frames(count: int, every: int | None) -> list[int]:
    """Every `every`-th of `count` frames (default: at most MAX_FRAMES), always the last."""
    step = every or max(1, math.ceil(count / MAX_FRAMES))
    frames = list(range(0, count, step))
    return frames if frames[-1] == count - 1 else [*frames, count - 1]


def _render_frames(run: Run, frames: list[int]) -> Iterator[np.ndarray]:
    """RGB images (h, w, 3) of the frames, on fixed axes (no layout pass per frame)."""
    fig = Figure(figsize=ANIMATION_SIZE, dpi=ANIMATION_DPI)
    fig.subplots_adjust(left=0.08, right=0.72, bottom=0.09, top=0.9)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for frame in frames:
        ax.clear()
        _draw_run_frame(ax, run, frame)
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()


def _write_gif(images: Iterator[np.ndarray], path: Path, fps: int) -> None:
    """An endless GIF whose last frame stays HOLD seconds."""
    frames = [
        Image.fromarray(image).convert("P", palette=Image.Palette.ADAPTIVE) for image in images
    ]
    durations = [round(1000 / fps)] * len(frames)
    durations[-1] = round(1000 * HOLD)
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=durations, loop=0)


def _write_mp4(images: Iterator[np.ndarray], path: Path, fps: int) -> None:
    """H.264 through ffmpeg; the last frame is repeated for HOLD seconds."""
    first = next(images)
    height, width = first.shape[:2]
    command = [
        "ffmpeg", "-loglevel", "error", "-y", "-f", "rawvideo", "-pix_fmt", "rgb24",
        "-s", f"{width}x{height}", "-r", str(fps), "-i", "-",
        "-c:v", "libx264", "-pix_fmt", "yuv420p", str(path),
    ]  # fmt: skip
    with subprocess.Popen(command, stdin=subprocess.PIPE) as ffmpeg:
        for last in chain([first], images):
            ffmpeg.stdin.write(last.tobytes())
        ffmpeg.stdin.write(last.tobytes() * round(fps * HOLD))
    if ffmpeg.returncode:
        raise RuntimeError(f"ffmpeg failed with code {ffmpeg.returncode} writing {path}")


def write_animation(run: Run, out: Path, fps: int, every: int | None, mp4: bool) -> Path:
    """The run as a GIF (or MP4), every `every`-th tick, the last frame held HOLD seconds."""
    path = out / f"{run.name}.{'mp4' if mp4 else 'gif'}"
    images = _render_frames(run, _animation_frames(len(run.ticks), every))
    (_write_mp4 if mp4 else _write_gif)(images, path, fps)
    return path


def render_bag(
    bag: Path,
    out: Path | None = None,
    times: list[float] | None = None,
    fps: int = 15,
    every: int | None = None,
    mp4: bool = False,
) -> list[Path]:
    """Snapshots and the animation of a recorded run; returns the written files."""
    if mp4 and shutil.which("ffmpeg") is None:
        raise RuntimeError("--mp4 needs ffmpeg on PATH (e.g. apt-get install ffmpeg); use --gif")
    run = read_run(bag)
    out = out or bag.parent / f"{bag.name}_render"
    out.mkdir(parents=True, exist_ok=True)
    last = len(run.ticks) - 1
    frames = sorted(set(nearest_frames(run, times))) if times else sorted({0, last // 2, last})
    return [*write_snapshots(run, frames, out), write_animation(run, out, fps, every, mp4)]


# --- strategies side by side (headless engine) ------------------------------------------


def _engine_snapshot(trial: Trial, **extra: Any) -> Snapshot:
    truth = trial.world.ground_truth()
    return Snapshot(
        tick=truth.tick,
        time=truth.time,
        positions=truth.positions,
        leader_mask=np.isin(truth.ids, truth.leader_ids),
        boundary_mask=np.asarray(trial.broadcasts.take(truth.ids).large_boundary, bool),
        failed_positions=np.empty((0, 2)),
        **extra,
    )


def capture_strategy(
    strategy: str, robots: int, leaders: int, ticks: list[int], seed: int, max_time: float
) -> list[Snapshot]:
    """Snapshots of one strategy at the sorted `ticks` (no failures); once it has
    disconnected, its last frame with the leaders' Steiner tree."""
    scenario, params = load_trial(
        None, strategy=strategy, robots=robots, leaders=leaders, seed=seed, max_time=max_time
    )
    trial = Trial(scenario, params)
    shots: list[Snapshot] = []
    while len(shots) < len(ticks):
        wanted = trial.world.tick == ticks[len(shots)]
        shot = _engine_snapshot(trial) if wanted else None
        outcome = trial.step()  # on disconnection the state is left as evaluated
        if outcome is not None:
            last = _engine_snapshot(
                trial,
                steiner=leader_steiner(outcome.leader_positions),
                note=f"disconnected at {outcome.t_disconnect:.1f} s",
            )
            return shots + [last] * (len(ticks) - len(shots))
        if shot is not None:
            shots.append(shot)
    return shots


def _panel_title(strategy: str, shot: Snapshot, time: float) -> str:
    if shot.steiner is None:
        return f"{STRATEGIES[strategy]}: t = {time:g} s"
    return f"{STRATEGIES[strategy]}: {shot.note}\nSteiner tree {shot.steiner[1].length:.1f} m"


def comparison_figure(
    out_stem: str | Path,
    robots: int = 400,
    leaders: int = 5,
    times: tuple[float, ...] = COMPARISON_TIMES,
    seed: int = 0,
) -> list[Path]:
    """The three strategies side by side (rows) at the sim times (columns): OUT.png, OUT.pdf."""
    scenario, _ = load_trial(None, robots=robots, leaders=leaders)
    ticks = sorted({int(round(t * scenario.tick_rate)) for t in times})
    max_time = ticks[-1] / scenario.tick_rate + 1.0
    with ProcessPoolExecutor(max_workers=len(STRATEGIES)) as pool:
        jobs = {
            s: pool.submit(capture_strategy, s, robots, leaders, ticks, seed, max_time)
            for s in STRATEGIES
        }
        rows = {s: job.result() for s, job in jobs.items()}
    fig = Figure(
        figsize=(PANEL_SIZE * len(ticks), PANEL_SIZE * len(STRATEGIES) + 0.8),
        dpi=150,
        layout="constrained",
    )
    axes = fig.subplots(len(STRATEGIES), len(ticks), squeeze=False)
    for row, (strategy, shots) in enumerate(rows.items()):
        for col, shot in enumerate(shots):
            ax = axes[row][col]
            draw_snapshot(
                ax, shot, scenario.radio_range, scenario.robot_radius, legend=False, show_time=False
            )
            ax.set_title(_panel_title(strategy, shot, ticks[col] / scenario.tick_rate))
    any_steiner = any(shot.steiner is not None for shots in rows.values() for shot in shots)
    fig.legend(
        handles=_legend_handles(False, any_steiner, None),
        loc="outside lower center",
        ncols=5,
        frameon=False,
    )
    fig.suptitle(f"{robots} robots, {leaders} leaders, seed {seed}")
    out_stem = Path(out_stem)
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [out_stem.with_suffix(".png"), out_stem.with_suffix(".pdf")]
    for path in paths:
        fig.savefig(path)
    return paths


# --- command line --------------------------------------------------------------------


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


def parse_arguments(argv: list[str] | None) -> argparse.Namespace:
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
        help="instead of a bag: base/leader/all side by side -> OUT.png, OUT.pdf",
    )
    parser.add_argument("--times", type=_times, help="sim times (s), comma separated")
    parser.add_argument("--out", type=Path, help="output directory (default BAG_render)")
    kind = parser.add_mutually_exclusive_group()
    kind.add_argument("--gif", action="store_true", help="animation as GIF (default)")
    kind.add_argument("--mp4", action="store_true", help="animation as MP4 (needs ffmpeg)")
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
    args = parse_arguments(argv)
    try:
        if args.comparison is not None:
            times = tuple(args.times or COMPARISON_TIMES)
            paths = comparison_figure(args.comparison, args.robots, args.leaders, times, args.seed)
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
