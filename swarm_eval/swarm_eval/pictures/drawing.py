"""Drawing swarm states with matplotlib: one frame, a run's snapshots, a run's animation frames.

Every frame is drawn by `draw_swarm`: robots as discs to scale, radio links (the world's radio
model, swarm_world.sensing.radio.links), boundary robots and leaders (star) in their own colours,
failed robots as crosses where they were last seen, the Steiner tree of the leaders at the
disconnection, the sim time in the corner, axes in metres, equal aspect, a legend.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from swarm_eval.pictures.recorded import Run
from swarm_eval.pictures.snapshot import Snapshot, Steiner
from swarm_world.sensing.radio import links as radio_links

ROBOT = "#56B4E9"
BOUNDARY = "#E69F00"
LEADER = "#D55E00"
EDGE = "#B0B0B0"
FAILED = "#000000"
STEINER = "#CC79A7"
"""Okabe-Ito colours (colour-blind safe) of the picture's elements."""
LINK_WIDTH = 0.5  # pt
DENSE_LINKS = 1500  # more links than this are drawn at half the width

SNAPSHOT_SIZE = (9.0, 7.0)  # inches
SNAPSHOT_DPI = 120  # -> 1080 x 840 px
ANIMATION_SIZE = (8.0, 6.0)
ANIMATION_DPI = 100  # -> 800 x 600 px
MAX_FRAMES = 150
"""Frames of an animation when no step is given."""


def legend_handles(failed: bool, steiner: bool, steiner_length: float | None) -> list[Line2D]:
    """Legend entries of the picture's elements; failed robots and the Steiner tree (with its
    length in m, if given) only when they are drawn."""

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
    swarm_world.sensing.radio.links returns them (each undirected link once or twice); leader_mask
    and boundary_mask (n,) bool; failed_positions (k, 2) where failed robots were last seen;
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
            handles=legend_handles(
                len(failed) > 0, steiner is not None, steiner[1].length if steiner else None
            ),
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
            frameon=False,
        )


def draw_snapshot(
    ax: Axes,
    shot: Snapshot,
    radio_range: float,
    radius: float,
    legend: bool = True,
    show_time: bool = True,
) -> None:
    """draw_swarm of a Snapshot, its links recomputed with the world's radio model (range and
    robot radius in m)."""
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


def draw_run_frame(ax: Axes, run: Run, frame: int) -> None:
    """Frame `frame` of a recorded run on the run's fixed axes, titled with its note."""
    shot = run.frames[frame]
    draw_snapshot(ax, shot, run.radio_range, run.robot_radius)
    (x0, x1), (y0, y1) = run.limits
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_title(run.title + (f"\n{shot.note}" if shot.note else ""))


def write_snapshots(run: Run, frames: list[int], out: Path) -> list[Path]:
    """One PNG per frame index, named after the run and the sim time; returns the paths."""
    paths = []
    for frame in frames:
        fig = Figure(figsize=SNAPSHOT_SIZE, dpi=SNAPSHOT_DPI, layout="constrained")
        draw_run_frame(fig.add_subplot(), run, frame)
        path = out / f"{run.name}_t{run.times[frame]:07.2f}s.png"
        fig.savefig(path)
        paths.append(path)
    return paths


def animation_frames(count: int, every: int | None) -> list[int]:
    """Every `every`-th of `count` frames (default: at most MAX_FRAMES), always the last."""
    step = every or max(1, math.ceil(count / MAX_FRAMES))
    frames = list(range(0, count, step))
    return frames if frames[-1] == count - 1 else [*frames, count - 1]


def frame_images(run: Run, frames: list[int]) -> Iterator[np.ndarray]:
    """RGB images (h, w, 3) uint8 of the frames, on fixed axes (no layout pass per frame)."""
    fig = Figure(figsize=ANIMATION_SIZE, dpi=ANIMATION_DPI)
    fig.subplots_adjust(left=0.08, right=0.72, bottom=0.09, top=0.9)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    for frame in frames:
        ax.clear()
        draw_run_frame(ax, run, frame)
        canvas.draw()
        yield np.asarray(canvas.buffer_rgba())[..., :3].copy()
