"""The results file, swarm-figure's grouping and the paired comparison, on constructed data."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path
from typing import Any, get_args, get_type_hints

import numpy as np
import pytest
from matplotlib.image import imread

from swarm_eval.config import load_trial, split_settings
from swarm_eval.experiments import comparison, figures, results
from swarm_eval.experiments.engine import TrialResult
from swarm_robot.params import STRATEGIES

REPO = Path(__file__).resolve().parents[1]
FILLER = {int: 1, float: 1.0, bool: True, str: "x"}


def trial_result(**values: Any) -> TrialResult:
    """A TrialResult with the given fields, every other one filled by its type."""
    hints = get_type_hints(TrialResult)
    filled = {}
    for f in fields(TrialResult):
        kinds = get_args(hints[f.name]) or (hints[f.name],)
        filled[f.name] = None if type(None) in kinds else FILLER[kinds[0]]
    return TrialResult(**{**filled, **values})


def write_trials(path: Path, trials: list[tuple[dict[str, Any], int, float]]) -> Path:
    """A results CSV and sidecar of made-up trials: (settings, seed, ratio_all) each, the
    settings any Scenario or controller keys, the configuration the real one they give."""
    writer = results.ResultWriter(path)
    configs = {}
    for settings, seed, ratio in trials:
        world, controller = split_settings(settings)
        scenario, params = load_trial(None, controller=controller, **world)
        config = results.configuration(scenario, params)
        digest = results.config_hash(config)
        configs[digest] = config
        result = trial_result(
            strategy=scenario.strategy,
            robots=scenario.robots,
            leaders=scenario.leaders,
            failure_rate=scenario.failure_rate,
            seed=seed,
            disconnected=True,
            t_disconnect=100.0,
            alive=scenario.robots,
            ratio_all=ratio,
            ratio_alive=ratio,
        )
        writer.write(result, digest, "test")
    writer.close()
    results.write_configs(path, configs)
    return path


def paper_like(path: Path) -> Path:
    """3 strategies x 3 failure rates x 5 seeds."""
    rng = np.random.default_rng(0)
    trials = [
        ({"strategy": strategy, "failure_rate": rate}, seed, level - 5 * rate + rng.normal(0, 0.02))
        for strategy, level in (("base", 0.1), ("leader", 0.25), ("all", 0.3))
        for rate in (0.0, 0.005, 0.01)
        for seed in range(5)
    ]
    return write_trials(path, trials)


def test_columns_follow_trial_result() -> None:
    assert results.COLUMNS == (*(f.name for f in fields(TrialResult)), "config", "version")


def test_configuration_hash_is_of_the_whole_configuration_but_the_seed() -> None:
    scenario, params = load_trial(None)
    base = results.config_hash(results.configuration(scenario, params))
    assert results.config_hash(results.configuration(scenario.replace(seed=7), params)) == base
    changed = [
        results.configuration(scenario.replace(message_loss=0.1), params),
        results.configuration(scenario, params.replace(weight_leader=2.0)),
        results.configuration(scenario, params.replace(use_density=False)),
    ]
    assert len({base, *(results.config_hash(c) for c in changed)}) == 4
    same = results.configuration(scenario, params.replace(weight_leader=1))
    assert results.config_hash(same) == base, "1 and 1.0 are the same weight"


def test_old_csv_is_read_with_configuration_unknown_and_a_warning() -> None:
    old = results.load(REPO / "docs" / "results_paper.csv")
    assert len(old.rows) == 600
    assert all(row["config"] is None and row["version"] is None for row in old.rows)
    assert any("configuration unknown" in w for w in old.warnings)
    assert old.setting(old.rows[0], "weight_leader") is None
    assert old.setting(old.rows[0], "strategy") == "base"


def test_duplicate_rows_and_a_partial_last_line_are_dropped(tmp_path: Path) -> None:
    path = paper_like(tmp_path / "r.csv")
    lines = path.read_text().splitlines(keepends=True)
    path.write_text("".join([*lines, *lines[1:6], lines[6][:20]]))
    loaded = results.load(path)
    assert len(loaded.rows) == 45
    assert len({results.trial_key(r) for r in loaded.rows}) == 45
    assert any("5 duplicate rows" in w for w in loaded.warnings)
    assert any("incomplete last line" in w for w in loaded.warnings)
    table = figures.summary_table(loaded).splitlines()
    assert all("| 5 | 5 |" in line for line in table[2:])


def test_writer_upgrades_an_old_header_and_keeps_its_rows(tmp_path: Path) -> None:
    path = tmp_path / "old.csv"
    old = (REPO / "docs" / "results_paper.csv").read_text().splitlines(keepends=True)
    path.write_text("".join(old[:4]))
    writer = results.ResultWriter(path)
    writer.write(trial_result(strategy="all", seed=9), "abc", "v")
    writer.close()
    rows = results.load(path).rows
    assert [r["config"] for r in rows] == [None, None, None, "abc"]
    assert [r["seed"] for r in rows[:3]] == [0, 0, 0]
    assert rows[0]["ratio_all"] == pytest.approx(float(old[1].split(",")[11]))


def test_foreign_results_file_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "results.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="not a swarm-sweep results CSV"):
        results.load(path)
    assert figures.main([str(path)]) == 2


def test_performance_figure_and_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv_path = paper_like(tmp_path / "synthetic.csv")
    png, pdf = figures.performance_figure(results.load(csv_path), tmp_path / "figure")
    assert pdf.read_bytes().startswith(b"%PDF")
    image = (imread(png)[..., :3] * 255).round().astype(int)
    width, height = figures.FIGSIZE
    assert image.shape == (round(height * figures.DPI), round(width * figures.DPI), 3)
    assert len(np.unique(image.reshape(-1, 3), axis=0)) > 50
    for strategy in ("base", "leader", "all"):
        colour = figures.STRATEGY_COLOURS[strategy]
        rgb = np.array([int(colour[k : k + 2], 16) for k in (1, 3, 5)])
        assert (np.abs(image - rgb).max(axis=2) <= 2).sum() > 100, colour

    assert figures.main([str(csv_path), "--out", str(tmp_path / "cli")]) == 0
    table = capsys.readouterr().out.splitlines()
    assert len(table) == 2 + 9
    assert table[2].startswith("| base | 0 | 5 | 5 |")
    assert (tmp_path / "cli.png").exists() and (tmp_path / "cli.pdf").exists()


def test_every_strategy_has_its_own_colour() -> None:
    assert set(figures.STRATEGY_COLOURS) == set(STRATEGIES)
    assert len(set(figures.STRATEGY_COLOURS.values())) == len(STRATEGIES)


def ablation(path: Path, shift: float = 0.1) -> Path:
    """Strategy all, weight_leader 1 and 2 on seeds 0-9: with 2, ratio_all is `shift` higher
    on every seed; use_density false lowers it by 0.05."""
    rng = np.random.default_rng(1)
    base = rng.uniform(0.05, 0.15, size=10)
    trials = [
        (
            {"strategy": "all", "weight_leader": w, "use_density": density},
            seed,
            base[seed] + (shift if w == 2 else 0.0) - (0.0 if density else 0.05),
        )
        for w in (1, 2)
        for density in (True, False)
        for seed in range(10)
    ]
    return write_trials(path, trials)


def test_figure_and_table_group_by_a_grid_key(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = ablation(tmp_path / "ablation.csv")
    loaded = results.load(path)
    table = figures.summary_table(loaded, ["weight_leader", "use_density"]).splitlines()
    assert table[0].startswith(
        "| strategy | failure rate (1/s) | weight_leader | use_density | n |"
    )
    rows = [line.split(" | ") for line in table[2:]]
    assert [(r[2], r[3], r[4]) for r in rows] == [
        ("1", "False", "10"),
        ("1", "True", "10"),
        ("2", "False", "10"),
        ("2", "True", "10"),
    ]
    base = np.random.default_rng(1).uniform(0.05, 0.15, size=10)
    medians = [float(r[6].split(" ")[0]) for r in rows]
    expected = [np.median(base) + s for s in (-0.05, 0.0, 0.05, 0.1)]
    np.testing.assert_allclose(medians, expected, atol=5e-4)

    assert figures.main([str(path), "--by", "weight_leader", "--out", str(tmp_path / "f")]) == 0
    captured = capsys.readouterr()
    assert "pools 2 configurations that differ in use_density: add --by" in captured.err
    assert (tmp_path / "f.png").exists()
    assert figures.main([str(path), "--by", "weight_leader", "--by", "use_density"]) == 0
    assert "pools" not in capsys.readouterr().err


def test_a_shift_on_every_seed_is_found_with_its_interval_and_p() -> None:
    a = np.random.default_rng(2).uniform(0.05, 0.15, size=10)
    found = comparison.paired_comparison(a, a + 0.1)
    assert found.n == 10
    assert found.difference == pytest.approx(0.1, abs=1e-12)
    assert found.low == pytest.approx(0.1, abs=1e-12) and found.high == pytest.approx(
        0.1, abs=1e-12
    )
    assert found.p_value < 0.01


def test_no_shift_gives_an_interval_around_zero_and_a_large_p() -> None:
    a = np.random.default_rng(3).uniform(0.05, 0.15, size=12)
    symmetric = np.array([0.02, -0.02, 0.03, -0.03, 0.01, -0.01] * 2)
    found = comparison.paired_comparison(a, a + symmetric)
    assert found.low < 0 < found.high
    assert found.p_value > 0.5


def test_compare_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = ablation(tmp_path / "ablation.csv")
    argv = [str(path), "--by", "use_density", "--compare", "weight_leader=1,2"]
    assert figures.main([*argv, "--out", str(tmp_path / "f")]) == 0
    lines = capsys.readouterr().out.splitlines()
    start = next(k for k, line in enumerate(lines) if line.startswith("| strategy | failure_rate"))
    compared = [line.split(" | ") for line in lines[start + 2 :]]
    assert [r[2] for r in compared] == ["False", "True"]
    for row in compared:
        assert row[3] == "10"
        assert row[6].startswith("+0.1000 [+0.1000, +0.1000]")
        assert float(row[7].rstrip(" |")) < 0.01

    assert figures.main([str(path), "--compare", "weight_leader=1,2"]) == 2
    assert "differ in use_density: add --by" in capsys.readouterr().err


def test_compare_two_strategies(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = paper_like(tmp_path / "strategies.csv")
    assert figures.main([str(path), "--compare", "leader,all", "--out", str(tmp_path / "f")]) == 0
    out = capsys.readouterr().out
    assert "strategy leader (A) against all (B)" in out
    compared = [line.split(" | ") for line in out.splitlines() if line.startswith("| 0")]
    assert [r[0] for r in compared] == ["| 0", "| 0.005", "| 0.01"]
    for row in compared:
        assert row[1] == "5" and 0.02 < float(row[4].split(" ")[0]) < 0.08, row


def test_readme_experiment_tables_are_the_committed_results() -> None:
    readme = (REPO / "README.md").read_text()
    loaded = results.load(REPO / "docs" / "results_ablation.csv")
    assert not loaded.warnings and len(loaded.rows) == 32 and len(loaded.configs) == 4
    by = ["weight_leader", "use_density"]
    for line in figures.summary_table(loaded, by).splitlines():
        assert line in readme
    compared = comparison.comparison_table(
        loaded, ("weight_leader", 1, 2), figures.axes_of(by), "ratio_all"
    )
    for line in compared.splitlines()[2:]:
        assert line in readme


def test_breakage_table_gives_the_medians_of_where_trials_broke(tmp_path: Path) -> None:
    path = tmp_path / "broke.csv"
    writer = results.ResultWriter(path)
    for seed, (detached, gap, leader) in enumerate(((3, 2.0, 1), (9, 4.0, 1), (30, 9.0, 0))):
        writer.write(
            trial_result(
                strategy="stretch",
                failure_rate=0.0,
                seed=seed,
                detached_robots=detached,
                detached_leaders=leader,
                gap_leader_m=gap,
                gap_robots=2 + seed,
                thin_share=0.1 * (seed + 1),
                steiner_length=100.0,
                tree_length=100.0 + 10 * seed,
            ),
            "c0ffee",
            "test",
        )
    writer.close()
    results.write_configs(path, {})
    table = figures.breakage_table(results.load(path)).splitlines()
    assert len(table) == 3
    cells = [c.strip() for c in table[2].strip("|").split("|")]
    assert cells == ["stretch", "0", "3", "9", "4.0", "3", "0.20", "67%", "1.100"]
    assert figures.breakage_table(results.load(paper_like(tmp_path / "paper.csv"))) == ""


def test_figure_reads_several_results_files_as_one(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    paper = paper_like(tmp_path / "paper.csv")
    ours = write_trials(
        tmp_path / "ours.csv",
        [({"strategy": "stretch", "failure_rate": 0.0}, seed, 0.35) for seed in range(5)],
    )
    assert figures.main([str(paper), str(ours), "--out", str(tmp_path / "both")]) == 0
    table = capsys.readouterr().out
    assert "| stretch | 0 | 5 | 5 | 0.350 [0.350, 0.350]" in table
    assert "| all | 0 | 5 |" in table
    assert (tmp_path / "both.png").exists()
