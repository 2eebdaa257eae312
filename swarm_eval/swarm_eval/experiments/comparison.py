"""Paired comparison of two strategies or two configuration values over the same seeds.

Trials of A and B that share a seed (the same initial placement) form pairs (a_i, b_i),
i = 1..n. The effect is the difference of medians, median(b) - median(a); its 95 % interval
is the 2.5th and 97.5th percentile of that difference over bootstrap resamples of the pairs
(n pairs drawn with replacement, `RESAMPLES` times, from a generator seeded with
`BOOTSTRAP_SEED`); the p-value is the two-sided Wilcoxon signed-rank test of b_i - a_i.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.stats import wilcoxon

from swarm_eval.experiments.results import Results, Row, differing_keys, group

RESAMPLES = 10_000
BOOTSTRAP_SEED = 0


@dataclass(frozen=True)
class Paired:
    """The comparison of paired samples a (n,) and b (n,)."""

    n: int
    median_a: float
    median_b: float
    difference: float
    low: float
    high: float
    p_value: float


def paired_comparison(a: np.ndarray, b: np.ndarray) -> Paired:
    """median(b) - median(a) with its bootstrap 95 % interval and the Wilcoxon p of b - a."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    draws = rng.integers(0, len(a), size=(RESAMPLES, len(a)))
    boot = np.median(b[draws], axis=1) - np.median(a[draws], axis=1)
    low, high = np.percentile(boot, [2.5, 97.5])
    differences = b - a
    p = 1.0 if not differences.any() else float(wilcoxon(differences).pvalue)
    return Paired(
        n=len(a),
        median_a=float(np.median(a)),
        median_b=float(np.median(b)),
        difference=float(np.median(b) - np.median(a)),
        low=float(low),
        high=float(high),
        p_value=p,
    )


def by_seed(results: Results, rows: list[Row], metric: str, side: str) -> dict[int, float]:
    """seed -> metric of the rows; ValueError if a seed has two rows (two configurations)."""
    out: dict[int, float] = {}
    for row in rows:
        if row[metric] is None:
            continue
        if row["seed"] in out:
            keys = ", ".join(differing_keys(results, rows)) or "unknown keys"
            raise ValueError(
                f"--compare: {side} has more than one trial of seed {row['seed']} in a group; "
                f"they differ in {keys}: add --by"
            )
        out[row["seed"]] = row[metric]
    return out


def comparison_table(
    results: Results, compare: tuple[str, Any, Any], axes: list[str], metric: str
) -> str:
    """Markdown table: per group of the other axes, the paired comparison of B against A."""
    key, a, b = compare
    if metric not in results.header:
        raise ValueError(f"--metric {metric}: not a column of the results")
    others = [axis for axis in axes if axis != key]
    sides = group(results, [*others, key])
    lines = [
        f"Paired comparison of {metric}: {key} {a} (A) against {b} (B) on the same seeds; "
        f"difference of medians B - A with a 95 % bootstrap interval ({RESAMPLES} resamples), "
        "Wilcoxon signed-rank p (two-sided)",
        "",
        "| "
        + "".join(f"{axis} | " for axis in others)
        + "pairs | median A | median B | B - A [95 % CI] | p |",
        "|" + "---|" * len(others) + "---:|---:|---:|---|---:|",
    ]
    for rest in dict.fromkeys(k[:-1] for k in sides):
        seeds_a = by_seed(results, sides.get((*rest, a), []), metric, f"{key} {a}")
        seeds_b = by_seed(results, sides.get((*rest, b), []), metric, f"{key} {b}")
        common = sorted(set(seeds_a) & set(seeds_b))
        if not common:
            continue
        c = paired_comparison([seeds_a[s] for s in common], [seeds_b[s] for s in common])
        cells = "".join(f"{v:g} | " if isinstance(v, float) else f"{v} | " for v in rest)
        lines.append(
            f"| {cells}{c.n} | {c.median_a:.4f} | {c.median_b:.4f} "
            f"| {c.difference:+.4f} [{c.low:+.4f}, {c.high:+.4f}] | {c.p_value:.2g} |"
        )
    if len(lines) == 4:
        raise ValueError(f"--compare: no seed has trials of both {key} {a} and {key} {b}")
    return "\n".join(lines)
