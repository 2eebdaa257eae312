"""Strategies side by side on one placement, run headless (`--comparison`).

The strategies (by default the paper's Base, Leader and All) run on the same scenario in the
headless engine (in parallel processes) and are drawn side by side at the given sim times,
like the paper's comparison figure. A
strategy that has disconnected by a time shows its last frame, marked 'disconnected at T',
with the leaders' Steiner tree.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_eval.pictures.drawing import draw_snapshot, legend_handles
from swarm_eval.pictures.snapshot import Snapshot, Steiner, leader_steiner

PAPER_STRATEGIES = ("base", "leader", "all")
PANEL_SIZE = 3.2  # inches per panel
COMPARISON_DPI = 150
COMPARISON_TIMES = (10.0, 20.0, 40.0, 70.0)


def _engine_snapshot(trial: Trial, steiner: Steiner | None = None, note: str = "") -> Snapshot:
    truth = trial.world.ground_truth()
    return Snapshot(
        tick=truth.tick,
        time=truth.time,
        positions=truth.positions,
        leader_mask=np.isin(truth.ids, truth.leader_ids),
        boundary_mask=np.asarray(trial.broadcasts.take(truth.ids).large_boundary, bool),
        failed_positions=np.empty((0, 2)),
        steiner=steiner,
        note=note,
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
        return f"{strategy.capitalize()}: t = {time:g} s"
    return f"{strategy.capitalize()}: {shot.note}\nSteiner tree {shot.steiner[1].length:.1f} m"


def comparison_figure(
    out_stem: str | Path,
    robots: int = 400,
    leaders: int = 5,
    times: tuple[float, ...] = COMPARISON_TIMES,
    seed: int = 0,
    strategies: tuple[str, ...] = PAPER_STRATEGIES,
) -> list[Path]:
    """The strategies side by side (rows) at the sim times in s (columns): OUT.png and
    OUT.pdf; returns their paths."""
    scenario, _ = load_trial(None, robots=robots, leaders=leaders)
    ticks = sorted({int(round(t * scenario.tick_rate)) for t in times})
    max_time = ticks[-1] / scenario.tick_rate + 1.0
    with ProcessPoolExecutor(max_workers=len(strategies)) as pool:
        jobs = {
            s: pool.submit(capture_strategy, s, robots, leaders, ticks, seed, max_time)
            for s in strategies
        }
        rows = {s: job.result() for s, job in jobs.items()}
    fig = Figure(
        figsize=(PANEL_SIZE * len(ticks), PANEL_SIZE * len(strategies) + 0.8),
        dpi=COMPARISON_DPI,
        layout="constrained",
    )
    axes = fig.subplots(len(strategies), len(ticks), squeeze=False)
    for row, (strategy, shots) in enumerate(rows.items()):
        for col, shot in enumerate(shots):
            ax = axes[row][col]
            draw_snapshot(
                ax, shot, scenario.radio_range, scenario.robot_radius, legend=False, show_time=False
            )
            ax.set_title(_panel_title(strategy, shot, ticks[col] / scenario.tick_rate))
    any_steiner = any(shot.steiner is not None for shots in rows.values() for shot in shots)
    fig.legend(
        handles=legend_handles(False, any_steiner, None),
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
