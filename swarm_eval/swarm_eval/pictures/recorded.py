"""A recorded run read from a rosbag2 bag as a list of snapshots.

The bag (written by `recorder`) is read with the independent `rosbags` reader, its message
types from the definitions stored in the bag. The run ends at the disconnection report: frames
after the report's tick (the world stops a moment later) are left out, and the last frame
carries the leaders' Steiner tree, the evaluation's yardstick.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from rosbags.highlevel import AnyReader

from swarm_eval.pictures.snapshot import Snapshot, leader_steiner
from swarm_robot import topics

MARGIN = 0.5
"""m of room around the swarm in a run's fixed axis limits."""


@dataclass(frozen=True)
class Outcome:
    """What the run's DisconnectionReport says: the tick and time (s) it was evaluated at,
    whether the swarm disconnected, the strategy, and the leaders' positions (L, 2) m."""

    tick: int
    time: float
    disconnected: bool
    strategy: str
    leader_positions: np.ndarray

    @classmethod
    def from_message(cls, report: Any) -> Outcome:
        """From a deserialized swarm_msgs/msg/DisconnectionReport."""
        return cls(
            tick=int(report.tick),
            time=float(report.time),
            disconnected=bool(report.disconnected),
            strategy=str(report.strategy),
            leader_positions=np.array([(p.x, p.y) for p in report.leader_positions], float),
        )


@dataclass(frozen=True)
class Run:
    """A recorded run: its frames in tick order and the constants of its world.

    robots is the number at the start, leaders the number of leaders, radio_range and
    robot_radius in m; outcome is None when the bag holds no disconnection report.
    """

    name: str
    frames: list[Snapshot]
    robots: int
    leaders: int
    radio_range: float
    robot_radius: float
    outcome: Outcome | None = None

    @cached_property
    def times(self) -> np.ndarray:
        """(F,) s, the sim time of every frame."""
        return np.array([frame.time for frame in self.frames])

    @cached_property
    def limits(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """Axis limits (x, y) in m that hold every frame."""
        every = np.vstack([frame.positions for frame in self.frames])
        low, high = every.min(axis=0) - MARGIN, every.max(axis=0) + MARGIN
        return (low[0], high[0]), (low[1], high[1])

    @property
    def title(self) -> str:
        """`name: N robots, L leaders[, strategy S]`."""
        strategy = f", strategy {self.outcome.strategy}" if self.outcome else ""
        return f"{self.name}: {self.robots} robots, {self.leaders} leaders{strategy}"

    def nearest_frames(self, times: list[float]) -> list[int]:
        """Index of the frame nearest to each sim time (s), clamped to the run."""
        return [int(np.abs(self.times - t).argmin()) for t in times]


def _messages(bag: Path, wanted: list[str]) -> dict[str, list[Any]]:
    """The deserialized messages of the wanted topics, per topic in bag order."""
    found: dict[str, list[Any]] = {topic: [] for topic in wanted}
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic in found]
        for connection, _, raw in reader.messages(connections=connections):
            found[connection.topic].append(reader.deserialize(raw, connection.msgtype))
    return found


def _frames(truths: list[Any], failures: list[Any], outcome: Outcome | None) -> list[Snapshot]:
    """One Snapshot per ground truth (sorted by tick), the last one evaluated when there is an
    outcome; a failed robot is drawn where it was last seen, from its failure's tick on."""
    robots = int(truths[0].robots)
    last_seen = np.full((robots, 2), np.nan)
    failed_at = sorted((int(m.tick), np.asarray(m.ids, np.int64)) for m in failures)
    failed: list[np.ndarray] = []
    leader_ids = np.asarray(truths[0].leader_ids, np.int64)
    frames = []
    for truth in truths:
        ids = np.asarray(truth.ids, np.int64)
        positions = np.column_stack((truth.x, truth.y))
        last_seen[ids] = positions
        while failed_at and failed_at[0][0] <= truth.tick:
            failed.append(failed_at.pop(0)[1])
        gone = last_seen[np.concatenate(failed)] if failed else np.empty((0, 2))
        frames.append(
            Snapshot(
                tick=int(truth.tick),
                time=float(truth.time),
                positions=positions,
                leader_mask=np.isin(ids, leader_ids),
                boundary_mask=np.asarray(truth.boundary, bool),
                failed_positions=gone[~np.isnan(gone).any(axis=1)],
            )
        )
    if outcome is not None:
        state = "disconnected" if outcome.disconnected else "still connected"
        frames[-1] = replace(
            frames[-1],
            steiner=leader_steiner(outcome.leader_positions),
            note=f"{state} at {outcome.time:.2f} s",
        )
    return frames


def read_run(bag: Path) -> Run:
    """The ground truth, failures and disconnection report of a bag as a Run."""
    found = _messages(bag, [topics.GROUND_TRUTH, topics.FAILURES, topics.DISCONNECTION])
    reports = found[topics.DISCONNECTION]
    outcome = Outcome.from_message(reports[-1]) if reports else None
    truths = sorted(found[topics.GROUND_TRUTH], key=lambda m: m.tick)
    if outcome is not None:
        truths = [m for m in truths if m.tick <= outcome.tick]
    if not truths:
        raise ValueError(f"{bag}: no {topics.GROUND_TRUTH} messages (up to the report)")
    first = truths[0]
    return Run(
        name=bag.name,
        frames=_frames(truths, found[topics.FAILURES], outcome),
        robots=int(first.robots),
        leaders=len(first.leader_ids),
        radio_range=float(first.radio_range),
        robot_radius=float(first.robot_radius),
        outcome=outcome,
    )
