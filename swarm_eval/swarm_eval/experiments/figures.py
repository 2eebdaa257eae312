"""The paper's "Relative performance" figure and summary tables, from a `swarm-sweep` CSV.

Top panel: ratio_all, the leaders' Steiner tree length at disconnection over (all robots x
range); bottom panel: ratio_alive, over (live robots x range). Per strategy the median over
the trials of each failure rate is a bold line, the first to third quartile a translucent
band; the dashed line is 0.3215, the 3.11-approximation for relay placement.

With `--by KEY` (any configuration key: a --grid key, a Scenario or controller key) the
trials are also grouped by KEY, which becomes the x axis (one line per strategy and failure
rate); the table has a row per group. `--compare A,B` (strategies) or `--compare KEY=A,B`
(values) adds the paired comparison of swarm_eval.experiments.comparison.

    swarm-figure results.csv --out results     # writes results.png, results.pdf, prints table
    swarm-figure results.csv --by weight_leader --compare weight_leader=1,2
    swarm-figure paper.csv ours.csv --out both  # several files read as one
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.colors import to_rgba
from matplotlib.figure import Figure
from matplotlib.ticker import FormatStrFormatter

from swarm_eval.experiments.comparison import comparison_table
from swarm_eval.experiments.results import Results, Row, combined, differing_keys, group, load
from swarm_eval.scoring.evaluation import APPROXIMATION_RATIO
from swarm_robot.params import STRATEGIES
from swarm_robot.schema import ConfigError, load_yaml_text

OKABE_ITO = ("#D55E00", "#0072B2", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000")
"""Colour-blind safe colours, one per strategy in STRATEGIES order."""
STRATEGY_COLOURS = dict(zip(STRATEGIES, OKABE_ITO, strict=False))


def colour(strategy: object) -> str:
    return STRATEGY_COLOURS.get(strategy, "0.4")


MARKERS = ("o", "s", "^", "D", "v", "P", "X")
LINESTYLES = ("-", "--", ":", "-.")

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
AXES = ("strategy", "failure_rate")
"""What a sweep always varies: every table and figure keeps them apart."""


def axes_of(by: list[str]) -> list[str]:
    """The grouping keys: strategy, failure rate, then the --by keys."""
    return list(dict.fromkeys([*AXES, *by]))


def quartiles(values: list[float]) -> tuple[float, float, float]:
    """First quartile, median, third quartile."""
    q1, median, q3 = np.percentile(values, [25, 50, 75])
    return float(q1), float(median), float(q3)


def values(rows: list[Row], column: str) -> list[Any]:
    """The column's values of the rows, without the missing ones."""
    return [row[column] for row in rows if row[column] is not None]


def label(value: Any) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def pooling_warnings(results: Results, groups: dict[tuple, list[Row]]) -> list[str]:
    """One warning per group whose rows have more than one configuration."""
    warnings = []
    for key, rows in groups.items():
        configs = {row["config"] for row in rows}
        if len(configs) > 1:
            keys = ", ".join(k for k in differing_keys(results, rows) if k not in AXES)
            warnings.append(
                f"group {'/'.join(map(label, key))} pools {len(configs)} configurations"
                + (f" that differ in {keys}: add --by" if keys else " (of unknown difference)")
            )
    return warnings


Series = dict[tuple, tuple[list[Any], np.ndarray]]
"""Per line (values of the grouping keys but x): x values (n,) and (3, n) Q1, median, Q3."""


def series(groups: dict[tuple, list[Row]], axes: list[str], x: str, column: str) -> Series:
    """The groups as lines over the key `x`."""
    at = axes.index(x)
    points: dict[tuple, list[tuple[Any, tuple[float, float, float]]]] = {}
    for key, rows in groups.items():
        line = key[:at] + key[at + 1 :]
        if values(rows, column):
            points.setdefault(line, []).append((key[at], quartiles(values(rows, column))))
    return {
        line: ([p[0] for p in pts], np.array([p[1] for p in pts]).T) for line, pts in points.items()
    }


def subtitle(rows: list[Row], groups: dict[tuple, list[Row]]) -> str:
    """Robots, leaders and trials per point, e.g. '400 robots, 5 leaders, 100 trials per point'."""

    def span(values: set[int]) -> str:
        low, high = min(values), max(values)
        return f"{low}" if low == high else f"{low}-{high}"

    robots = span({row["robots"] for row in rows})
    leaders = span({row["leaders"] for row in rows})
    trials = span({len(members) for members in groups.values()})
    return f"{robots} robots, {leaders} leaders, {trials} trials per point"


def positions(xs: list[Any]) -> tuple[Callable[[Any], float], list[Any] | None]:
    """x coordinates of values: the numbers themselves, else categories 0, 1, ... (their
    labels are returned for the ticks)."""
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in xs):
        return float, None
    categories = list(dict.fromkeys(xs))
    return categories.index, categories


def styles(lines: list[tuple], names: list[str]) -> dict[tuple, tuple[str, str, str, str]]:
    """Per line: label, colour (of its strategy; of the other keys that vary between lines when
    there is one strategy), marker and line style (of those other keys)."""
    varying = [
        k
        for k, name in enumerate(names)
        if name != "strategy" and len({line[k] for line in lines}) > 1
    ]
    rests = list(dict.fromkeys(tuple(line[k] for k in varying) for line in lines))
    strategies = {line[names.index("strategy")] for line in lines} if "strategy" in names else ()
    out = {}
    for line in lines:
        strategy = line[names.index("strategy")] if "strategy" in names else None
        index = rests.index(tuple(line[k] for k in varying))
        parts = [str(strategy).capitalize()] if strategy is not None else []
        parts += [f"{names[k]} {label(line[k])}" for k in varying]
        out[line] = (
            ", ".join(parts),
            colour(strategy) if len(strategies) > 1 or not varying else OKABE_ITO[index % 7],
            MARKERS[index % len(MARKERS)],
            LINESTYLES[index % len(LINESTYLES)],
        )
    return out


def draw(fig: Figure, results: Results, by: list[str]) -> None:
    """The two panels on `fig`, over failure rate or the first --by key."""
    axes, x = axes_of(by), (by[0] if by else "failure_rate")
    groups = group(results, axes)
    names = [a for a in axes if a != x]
    xs = [key[axes.index(x)] for key in groups]
    place, categories = positions(xs)
    panels = fig.subplots(2, 1, sharex=True)
    for ax, (column, ylabel) in zip(panels, PANELS, strict=True):
        lines = series(groups, axes, x, column)
        for line, (label_, colour, marker, linestyle) in styles(list(lines), names).items():
            at, (q1, median, q3) = lines[line]
            coords = [place(v) for v in at]
            ax.fill_between(
                coords,
                q1,
                q3,
                facecolor=to_rgba(colour, 0.15),
                edgecolor=to_rgba(colour, 0.6),
                linewidth=0.6,
            )
            ax.plot(
                coords,
                median,
                color=colour,
                marker=marker,
                linestyle=linestyle,
                markersize=4,
                label=label_,
            )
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
    fig.suptitle(f"Relative performance\n{subtitle(results.rows, groups)}")
    fig.legend(
        *panels[0].get_legend_handles_labels(),
        loc="outside lower center",
        ncols=2,
        frameon=False,
        handlelength=2.2,
        columnspacing=1.2,
    )
    if x == "failure_rate":
        panels[1].set_xlabel("Failure rate (probability per robot per simulated s)")
    else:
        panels[1].set_xlabel(x)
    if categories is None:
        panels[1].xaxis.set_major_formatter(FormatStrFormatter("%g"))
    else:
        panels[1].set_xticks(range(len(categories)), [label(c) for c in categories])


def performance_figure(results: Results, out_stem: str | Path, by: list[str] = ()) -> list[Path]:
    """Draw the figure of a sweep's results to OUT_STEM.png (dpi 200) and .pdf; the paths."""
    if not results.rows:
        raise ValueError("no trials")
    with matplotlib.rc_context(STYLE):
        fig = Figure(figsize=FIGSIZE, layout="constrained")
        draw(fig, results, list(by))
        paths = [Path(f"{out_stem}.png"), Path(f"{out_stem}.pdf")]
        for path in paths:
            path.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(path, dpi=DPI)
    return paths


def summary_table(results: Results, by: list[str] = ()) -> str:
    """Markdown table: per group n, ratio quartiles, t_disconnect, alive (medians)."""
    axes = axes_of(list(by))
    extra = axes[len(AXES) :]
    lines = [
        "| strategy | failure rate (1/s) | "
        + "".join(f"{key} | " for key in extra)
        + "n | disconnected | ratio_all median [Q1, Q3] "
        "| ratio_alive median [Q1, Q3] | t_disconnect median (s) | alive median |",
        "|---|---:|" + "---:|" * len(extra) + "---:|---:|---|---|---:|---:|",
    ]
    for key, members in group(results, axes).items():
        ratios = [quartiles(values(members, c)) for c in ("ratio_all", "ratio_alive")]
        q_all, q_alive = (f"{m:.3f} [{a:.3f}, {b:.3f}]" for a, m, b in ratios)
        t = np.median(values(members, "t_disconnect"))
        alive = np.median(values(members, "alive"))
        disconnected = sum(values(members, "disconnected"))
        cells = " | ".join(label(v) for v in key)
        lines.append(
            f"| {cells} | {len(members)} | {disconnected} | {q_all} "
            f"| {q_alive} | {t:.1f} | {alive:g} |"
        )
    return "\n".join(lines)


BREAKAGE = (
    ("detached_robots", "detached robots", "{:g}"),
    ("gap_leader_m", "gap to nearest leader (m)", "{:.1f}"),
    ("gap_robots", "robots near the gap", "{:g}"),
    ("thin_share", "share with <= 2 neighbours", "{:.2f}"),
)
"""Columns of swarm_eval.scoring.diagnostics summarised by `breakage_table`: name, heading,
format."""


def breakage_table(results: Results, by: list[str] = ()) -> str:
    """Markdown table of where the disconnected trials broke (medians per group), and the
    swarm's own tree against the leaders' Steiner tree; empty if no row has diagnostics."""
    axes = axes_of(list(by))
    heading = [*(a.replace("_", " ") for a in axes), "n", *(h for _, h, _ in BREAKAGE)]
    lines = [
        "| " + " | ".join([*heading, "leader detached", "swarm tree / Steiner"]) + " |",
        "|---|" + "---:|" * (len(heading) + 1),
    ]
    for key, members in group(results, axes).items():
        broke = [r for r in members if r.get("detached_robots") is not None]
        if not broke:
            continue
        cells = [label(v) for v in key] + [str(len(broke))]
        cells += [form.format(np.median(values(broke, name))) for name, _, form in BREAKAGE]
        cells.append(f"{np.mean([r['detached_leaders'] > 0 for r in broke]):.0%}")
        excess = [r["tree_length"] / r["steiner_length"] for r in broke]
        cells.append(f"{np.nanmedian(excess):.3f}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) if len(lines) > 2 else ""


def compare_argument(text: str) -> tuple[str, Any, Any]:
    """argparse type: 'A,B' (two strategies) or 'KEY=A,B' (two values of KEY)."""
    key, sep, pair = text.rpartition("=")
    items = pair.split(",")
    if len(items) != 2 or not all(item.strip() for item in items) or (sep and not key):
        raise argparse.ArgumentTypeError(f"expected A,B or KEY=A,B, got {text!r}")
    if not sep:
        return "strategy", items[0].strip(), items[1].strip()
    try:
        a, b = (load_yaml_text(item, key) for item in items)
    except ConfigError as error:
        raise argparse.ArgumentTypeError(str(error)) from error
    return key.strip(), a, b


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="swarm-figure",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "results", type=Path, nargs="+", help="CSV(s) written by swarm-sweep, read as one"
    )
    ap.add_argument(
        "--out", type=Path, help="output stem (default: the first CSV's path without .csv)"
    )
    ap.add_argument(
        "--by",
        action="append",
        default=[],
        metavar="KEY",
        help="also group by this configuration key (repeatable; the first is the x axis)",
    )
    ap.add_argument(
        "--compare",
        type=compare_argument,
        metavar="A,B | KEY=A,B",
        help="paired comparison over the same seeds of two strategies or two values of KEY",
    )
    ap.add_argument("--metric", default="ratio_all", help="column compared (default ratio_all)")
    args = ap.parse_args(argv)
    try:
        results = combined([load(path) for path in args.results])
        groups = group(results, axes_of(args.by))
        for warning in [*results.warnings, *pooling_warnings(results, groups)]:
            print(f"swarm-figure: warning: {warning}", file=sys.stderr)
        stem = args.out or args.results[0].with_suffix("")
        paths = performance_figure(results, stem, args.by)
        for path in paths:
            print(f"swarm-figure: wrote {path}", file=sys.stderr)
        print(summary_table(results, args.by))
        breakage = breakage_table(results, args.by)
        if breakage:
            print()
            print(breakage)
        if args.compare:
            print()
            print(comparison_table(results, args.compare, axes_of(args.by), args.metric))
    except (OSError, ValueError) as error:
        print(f"swarm-figure: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
