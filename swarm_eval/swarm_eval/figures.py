"""The paper's "Relative performance" figure and a summary table, from a `swarm-sweep` CSV.

Top panel: ratio_all, the leaders' Steiner tree length at disconnection over (all robots x
range); bottom panel: ratio_alive, over (live robots x range). Per strategy the median over
the trials of each failure rate is a bold line, the first to third quartile a translucent
band; the dashed line is 0.3215, the 3.11-approximation for relay placement.

    swarm-figure results.csv --out results     # writes results.png, results.pdf, prints table
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter

from swarm_eval.evaluation import APPROXIMATION_RATIO
from swarm_eval.sweep import Row, read_results

STRATEGY_STYLES = {
    "base": ("Base", "#D55E00", "o"),
    "leader": ("Leader", "#0072B2", "s"),
    "all": ("All", "#009E73", "^"),
}
"""Label, colour (Okabe-Ito, colour-blind safe) and marker of each strategy."""

PANELS = (
    ("ratio_all", "Steiner length /\n(all robots × range)"),
    ("ratio_alive", "Steiner length /\n(live robots × range)"),
)
FIGSIZE = (3.5, 5.0)
"""inches: one IEEE column wide."""
DPI = 200
STYLE = {
    "font.size": 8,
    "axes.labelsize": 8,
    "axes.titlesize": 8,
    "legend.fontsize": 8,
    "xtick.labelsize": 8,
    "ytick.labelsize": 8,
    "lines.linewidth": 2.0,
}

Cell = tuple[str, float]
"""(strategy, failure rate)."""


def cells(rows: list[Row]) -> dict[Cell, list[Row]]:
    """Rows grouped by (strategy, failure rate), strategies in paper order, rates ascending."""
    order = {s: k for k, s in enumerate(STRATEGY_STYLES)}
    groups: dict[Cell, list[Row]] = {}
    for row in sorted(rows, key=lambda r: (order.get(r["strategy"], 99), r["failure_rate"])):
        groups.setdefault((row["strategy"], row["failure_rate"]), []).append(row)
    return groups


def quartiles(values: list[float]) -> tuple[float, float, float]:
    """First quartile, median, third quartile."""
    q1, median, q3 = np.percentile(values, [25, 50, 75])
    return float(q1), float(median), float(q3)


def curves(groups: dict[Cell, list[Row]], column: str) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per strategy: failure rates (n,) and (3, n) first quartile, median, third quartile."""
    points: dict[str, list[tuple[float, tuple[float, float, float]]]] = {}
    for (strategy, rate), members in groups.items():
        points.setdefault(strategy, []).append((rate, quartiles([row[column] for row in members])))
    return {
        s: (np.array([p[0] for p in pts]), np.array([p[1] for p in pts]).T)
        for s, pts in points.items()
    }


def subtitle(rows: list[Row], groups: dict[Cell, list[Row]]) -> str:
    """Robots, leaders and trials per point, e.g. '400 robots, 5 leaders, 100 trials per point'."""

    def span(values: set[int]) -> str:
        low, high = min(values), max(values)
        return f"{low}" if low == high else f"{low}-{high}"

    robots = span({row["robots"] for row in rows})
    leaders = span({row["leaders"] for row in rows})
    trials = span({len(members) for members in groups.values()})
    return f"{robots} robots, {leaders} leaders, {trials} trials per point"


def draw(fig: Figure, rows: list[Row]) -> None:
    """The two panels on `fig`."""
    groups = cells(rows)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, (column, ylabel) in zip(axes, PANELS, strict=True):
        for strategy, (rates, (q1, median, q3)) in curves(groups, column).items():
            label, colour, marker = STRATEGY_STYLES.get(strategy, (strategy, "0.4", "x"))
            ax.fill_between(
                rates,
                q1,
                q3,
                facecolor=to_rgba(colour, 0.15),
                edgecolor=to_rgba(colour, 0.6),
                linewidth=0.6,
            )
            ax.plot(rates, median, color=colour, marker=marker, markersize=4, label=label)
        ax.axhline(
            APPROXIMATION_RATIO,
            color="0.25",
            linestyle="--",
            linewidth=1.0,
            label=f"3.11-approx. ({APPROXIMATION_RATIO:.4f})",
        )
        ax.set_ylabel(ylabel)
        ax.set_ylim(bottom=0)
        ax.grid(True, alpha=0.35, linewidth=0.6)
    fig.suptitle(f"Relative performance\n{subtitle(rows, groups)}")
    fig.legend(
        *axes[0].get_legend_handles_labels(),
        loc="outside lower center",
        ncols=2,
        frameon=False,
        handlelength=2.2,
        columnspacing=1.2,
    )
    axes[1].set_xlabel("Failure rate (probability per robot per simulated s)")
    axes[1].xaxis.set_major_formatter(FormatStrFormatter("%g"))


def performance_figure(csv_path: str | Path, out_stem: str | Path) -> list[Path]:
    """Draw the figure of a sweep CSV to OUT_STEM.png (dpi 200) and .pdf; the paths."""
    rows = read_results(csv_path)
    if not rows:
        raise ValueError(f"{csv_path}: no trials")
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=FIGSIZE, layout="constrained")
        draw(fig, rows)
        paths = [Path(f"{out_stem}.png"), Path(f"{out_stem}.pdf")]
        for path in paths:
            path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=DPI)
    return paths


def summary_table(csv_path: str | Path) -> str:
    """Markdown table: per (strategy, failure rate) n, ratio quartiles, t_disconnect, alive."""
    lines = [
        "| strategy | failure rate (1/s) | n | disconnected | ratio_all median [Q1, Q3] "
        "| ratio_alive median [Q1, Q3] | t_disconnect median (s) | alive median |",
        "|---|---:|---:|---:|---|---|---:|---:|",
    ]
    for (strategy, rate), members in cells(read_results(csv_path)).items():
        ratios = [quartiles([row[c] for row in members]) for c in ("ratio_all", "ratio_alive")]
        q_all, q_alive = (f"{m:.3f} [{a:.3f}, {b:.3f}]" for a, m, b in ratios)
        t = np.median([row["t_disconnect"] for row in members])
        alive = np.median([row["alive"] for row in members])
        disconnected = sum(row["disconnected"] for row in members)
        lines.append(
            f"| {strategy} | {rate:g} | {len(members)} | {disconnected} | {q_all} "
            f"| {q_alive} | {t:.1f} | {alive:g} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="swarm-figure",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("results", type=Path, help="CSV written by swarm-sweep")
    ap.add_argument("--out", type=Path, help="output stem (default: the CSV's path without .csv)")
    args = ap.parse_args(argv)
    try:
        paths = performance_figure(args.results, args.out or args.results.with_suffix(""))
    except (OSError, ValueError) as error:
        print(f"swarm-figure: {error}", file=sys.stderr)
        return 2
    for path in paths:
        print(f"swarm-figure: wrote {path}", file=sys.stderr)
    print(summary_table(args.results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
