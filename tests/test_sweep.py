"""swarm-sweep and swarm-figure on small real trials: rows, resume, grids, Dask, signals, lock."""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import pytest

from swarm_eval.config import load_trial
from swarm_eval.experiments import results, sweep
from swarm_eval.experiments.engine import Trial

ARENA = 2.0
"""m: 20 robots as dense as 400 in the default 10 m arena."""
VOLATILE = ("wall_s", "steps_per_s")


@pytest.fixture(scope="module")
def config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("config") / "small.yaml"
    path.write_text(f"arena: {ARENA}\n")
    return path


def sweep_argv(out: Path, config: Path, rates: str = "0,0.05", trials: int = 2) -> list[str]:
    """2 strategies, 20 robots, 2 leaders, 5 simulated s, 2 workers."""
    return [
        "--strategies",
        "base,all",
        "--failure-rates",
        rates,
        "--trials",
        str(trials),
        "--robots",
        "20",
        "--leaders",
        "2",
        "--max-time",
        "5",
        "--config",
        str(config),
        "--workers",
        "2",
        "--out",
        str(out),
    ]


def exit_code(main: Callable[[list[str]], int], argv: list[str]) -> int:
    """The exit code of a console main, whether returned or raised by argparse."""
    try:
        return main(argv)
    except SystemExit as exit_:
        return int(exit_.code)


def stable(rows: list[results.Row]) -> list[results.Row]:
    """Rows sorted by key, without the timing columns."""
    return sorted(
        ({k: v for k, v in row.items() if k not in VOLATILE} for row in rows),
        key=lambda row: tuple(row[k] for k in results.IDENTITY),
    )


def rows_of(path: Path) -> list[results.Row]:
    return results.load(path).rows


@pytest.fixture(scope="module")
def local_csv(tmp_path_factory: pytest.TempPathFactory, config: Path) -> Path:
    """2 strategies x 2 failure rates x 2 seeds on the local pool."""
    out = tmp_path_factory.mktemp("local") / "results.csv"
    assert sweep.main(sweep_argv(out, config)) == 0
    return out


def test_sweep_writes_one_row_per_trial_and_resumes(
    local_csv: Path, config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.csv"
    shutil.copy(local_csv, out)
    shutil.copy(results.sidecar_path(local_csv), results.sidecar_path(out))
    lines = out.read_text().splitlines(keepends=True)
    assert lines[0].strip().split(",") == list(results.COLUMNS)
    rows = rows_of(out)
    assert len(rows) == 8
    assert {results.trial_key(r)[1:] for r in rows} == {
        (s, 20, 2, r, k) for s in ("base", "all") for r in (0.0, 0.05) for k in (0, 1)
    }
    configs = results.read_configs(out)
    assert {row["config"] for row in rows} == set(configs) and len(configs) == 4
    for row in rows:
        scenario = configs[row["config"]]["scenario"]
        assert (scenario["strategy"], scenario["failure_rate"], scenario["arena"]) == (
            row["strategy"],
            row["failure_rate"],
            ARENA,
        )
        assert row["version"]

    assert sweep.main(sweep_argv(out, config)) == 0
    assert out.read_text() == "".join(lines)
    assert "nothing to do" in capsys.readouterr().err

    kept = [lines[0], *lines[1:8:2], *lines[8:]]
    out.write_text("".join(kept) + lines[2][:25])
    assert sweep.main(sweep_argv(out, config)) == 0
    err = capsys.readouterr().err
    assert "ignoring the incomplete last line" in err
    assert "5 already in" in err
    assert re.search(r"done: 3 trials .* worker CPU [\d:]+ \(\d+ trials per core-hour\)", err)
    after = out.read_text().splitlines(keepends=True)
    assert after[: len(kept)] == kept and len(after) == len(lines)
    assert stable(rows_of(out)) == stable(rows)


def test_same_trial_gives_same_result() -> None:
    scenario, params = load_trial(
        None,
        robots=20,
        leaders=2,
        max_time=5.0,
        failure_rate=0.05,
        strategy="all",
        seed=0,
        arena=ARENA,
    )
    first, second = (Trial(scenario, params).run() for _ in range(2))
    assert first.steps > 0 and first.alive < 20, "pick a seed whose trial runs and loses robots"
    assert stable([asdict(first)]) == stable([asdict(second)])


def test_dask_cluster_gives_the_same_rows(
    local_csv: Path, config: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dask.distributed import LocalCluster

    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(sys.path))
    out = tmp_path / "dask.csv"
    with LocalCluster(
        n_workers=2, processes=True, threads_per_worker=1, dashboard_address=":0"
    ) as cluster:
        assert sweep.main([*sweep_argv(out, config), "--scheduler", cluster.scheduler_address]) == 0
    assert stable(rows_of(out)) == stable(rows_of(local_csv))


def wait_for_rows(path: Path, rows: int, process: subprocess.Popen, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not (path.exists() and path.read_text().count("\n") > rows):
        assert process.poll() is None, process.communicate()
        assert time.monotonic() < deadline, "no row appeared"
        time.sleep(0.05)


GRID = ["--grid", "weight_leader=1,2", "--grid", "use_density=true,false"]


def grid_argv(out: Path, seeds: str = "0-2") -> list[str]:
    """Strategy all x 2 weight_leader x 2 use_density x the seeds; 30 robots, 3 leaders, 4 s."""
    return [
        *("--strategies", "all", "--failure-rates", "0", *GRID, "--seeds", seeds),
        *("--robots", "30", "--leaders", "3", "--max-time", "4", "--workers", "2"),
        *("--out", str(out)),
    ]


def start_sweep(argv: list[str]) -> subprocess.Popen:
    """The installed swarm-sweep command, as a user starts it."""
    command = shutil.which("swarm-sweep")
    assert command, "swarm-sweep is not on PATH: source env.sh"
    return subprocess.Popen(
        [command, *argv], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
    )


def test_grid_sweep_resumes_after_ctrl_c(tmp_path: Path) -> None:
    out = tmp_path / "grid.csv"
    process = start_sweep(grid_argv(out))
    wait_for_rows(out, 1, process, timeout=120)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == sweep.EXIT_INTERRUPTED, stderr
    assert "12 trials of 4 configurations (1 strategy x 1 failure rate x 2 weight_leader x " in (
        stderr
    )
    assert "interrupted" in stderr and "resume" in stderr
    assert not out.with_name("grid.csv.lock").exists()
    text = out.read_text()
    done = rows_of(out)
    assert 1 <= len(done) < 12 and text.endswith("\n")

    again = start_sweep([*grid_argv(out), "--plot"])
    table, stderr = again.communicate(timeout=300)
    assert again.returncode == 0, stderr
    assert table.startswith("| strategy | failure rate (1/s) | weight_leader | use_density | n |")
    assert len(table.splitlines()) == 2 + 4 and out.with_suffix(".png").exists()
    assert f"{len(done)} already in" in stderr and f"{12 - len(done)} to run" in stderr
    assert out.read_text().startswith(text)
    rows = rows_of(out)
    assert len(rows) == 12 and len({results.trial_key(r) for r in rows}) == 12
    configs = results.read_configs(out)
    settings = {
        (c["controller"]["weight_leader"], c["controller"]["use_density"])
        for c in (configs[row["config"]] for row in rows)
    }
    assert settings == {(1.0, True), (1.0, False), (2.0, True), (2.0, False)}
    assert {row["seed"] for row in rows} == {0, 1, 2}


def test_changed_configuration_reruns_its_trials(
    local_csv: Path, config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "results.csv"
    shutil.copy(local_csv, out)
    shutil.copy(results.sidecar_path(local_csv), results.sidecar_path(out))
    changed = tmp_path / "changed.yaml"
    changed.write_text(f"{config.read_text()}controller:\n  weight_help: 1.0\n")
    argv = sweep_argv(out, changed)
    assert sweep.main(argv) == 0
    assert "0 already in" in capsys.readouterr().err
    rows = rows_of(out)
    assert len(rows) == 16 and len(results.read_configs(out)) == 8
    helps = {results.read_configs(out)[r["config"]]["controller"]["weight_help"] for r in rows}
    assert helps == {0.3, 1.0}
    assert sweep.main(argv) == 0
    assert "nothing to do: all 8 trials" in capsys.readouterr().err


def test_an_old_csv_as_out_is_kept_and_never_matched(
    config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], repo_root: Path
) -> None:
    out = tmp_path / "old.csv"
    old = (repo_root / "docs" / "results_paper.csv").read_text().splitlines(keepends=True)
    out.write_text("".join(old[:3]))
    assert sweep.main(sweep_argv(out, config)) == 0
    err = capsys.readouterr().err
    assert "configuration unknown" in err and "0 already in" in err
    rows = rows_of(out)
    assert len(rows) == 2 + 8
    assert [r["config"] for r in rows[:2]] == [None, None] and all(r["config"] for r in rows[2:])


@pytest.mark.parametrize(
    "text, seeds",
    [("0-9,20,25-29", [*range(10), 20, *range(25, 30)]), ("3", [3]), ("5-5,2,5", [5, 2])],
)
def test_seed_lists(text: str, seeds: list[int]) -> None:
    assert sweep.seed_list(text) == seeds


def test_seeds_choose_the_placements(config: Path, tmp_path: Path) -> None:
    out = tmp_path / "seeds.csv"
    argv = sweep_argv(out, config, rates="0")
    argv[argv.index("--trials") : argv.index("--trials") + 2] = ["--seeds", "3,5-6"]
    assert sweep.main([*argv, "--strategies", "all"]) == 0
    assert sorted(row["seed"] for row in rows_of(out)) == [3, 5, 6]


def descendants(pid: int) -> set[int]:
    """The processes below `pid`, from /proc."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def running(pids: set[int]) -> set[int]:
    """The pids that still run (neither gone nor zombies)."""
    alive = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.add(pid)
    return alive


def wait_gone(pids: set[int], timeout: float) -> set[int]:
    deadline = time.monotonic() + timeout
    while running(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return running(pids)


def started_sweep(out: Path) -> tuple[subprocess.Popen, set[int]]:
    """A grid sweep that has finished a trial, and its workers and resource tracker."""
    process = start_sweep(grid_argv(out, seeds="0-9"))
    wait_for_rows(out, 1, process, timeout=120)
    children = descendants(process.pid)
    assert len(children) >= 3, "2 workers and the resource tracker"
    return process, children


def test_second_sweep_refuses_and_sigterm_stops_the_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "grid.csv"
    first, children = started_sweep(out)
    assert sweep.main(grid_argv(out, seeds="0-9")) == sweep.EXIT_BUSY
    err = capsys.readouterr().err
    assert f"is in use by another sweep: pid {first.pid}" in err and "--seeds 0-9" in err

    first.send_signal(signal.SIGTERM)
    _, stderr = first.communicate(timeout=60)
    assert first.returncode == 128 + signal.SIGTERM, stderr
    assert "Traceback" not in stderr
    assert not wait_gone(children, timeout=10)
    assert not out.with_name("grid.csv.lock").exists()
    assert len({results.trial_key(r) for r in rows_of(out)}) == len(rows_of(out))


def test_sigkill_takes_the_workers_and_resource_tracker_along(tmp_path: Path) -> None:
    out = tmp_path / "grid.csv"
    process, children = started_sweep(out)
    process.kill()
    process.wait(timeout=10)
    assert not wait_gone(children, timeout=10)
    with sweep.OutputLock(out, "the next sweep"):
        assert "the next sweep" in out.with_name("grid.csv.lock").read_text()


@pytest.mark.parametrize(
    "bad",
    [
        ["--strategies", "base,fast"],
        ["--strategies", ","],
        ["--failure-rates", "-0.1"],
        ["--failure-rates", "0,x"],
        ["--trials", "0"],
        ["--robots", "0"],
        ["--workers", "0"],
        ["--max-time", "-1"],
        ["--config", "/nonexistent/trial.yaml"],
        ["--seeds", "3-1"],
        ["--seeds", "x"],
        ["--seeds", "0-2", "--trials", "3"],
        ["--grid", "strategy=base,all"],
        ["--grid", "no_such_key=1,2"],
        ["--grid", "radio_range=-1"],
        ["--grid", "weight_leader"],
        ["--grid", "robots=30,40"],
        ["--grid", "weight_leader=1", "--grid", "weight_leader=2"],
    ],
)
def test_bad_arguments_exit_2(bad: list[str], config: Path, tmp_path: Path) -> None:
    out = tmp_path / "results.csv"
    assert exit_code(sweep.main, [*sweep_argv(out, config), *bad]) == 2
    assert not out.exists()
