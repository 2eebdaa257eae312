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

from swarm_eval import results, sweep
from swarm_eval.config import load_trial
from swarm_eval.engine import Trial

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
    out.write_text("".join(kept))
    assert sweep.main(sweep_argv(out, config)) == 0
    err = capsys.readouterr().err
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


def test_ctrl_c_keeps_finished_rows_and_rerun_completes(config: Path, tmp_path: Path) -> None:
    out = tmp_path / "results.csv"
    argv = sweep_argv(out, config, rates="0,0.05,0.1", trials=3)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    process = subprocess.Popen(
        [sys.executable, "-m", "swarm_eval.sweep", *argv],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    wait_for_rows(out, 1, process, timeout=60)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=20)
    assert process.returncode == sweep.EXIT_INTERRUPTED, stderr
    assert "interrupted" in stderr and "resume" in stderr

    text = out.read_text()
    assert text.endswith("\n")
    done = rows_of(out)
    assert 1 <= len(done) < 18
    assert len({results.trial_key(r) for r in done}) == len(done)

    assert sweep.main(argv) == 0
    rows = rows_of(out)
    assert len(rows) == 18 and len({results.trial_key(r) for r in rows}) == 18
    assert out.read_text().startswith(text)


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
    ],
)
def test_bad_arguments_exit_2(bad: list[str], config: Path, tmp_path: Path) -> None:
    out = tmp_path / "results.csv"
    assert exit_code(sweep.main, [*sweep_argv(out, config), *bad]) == 2
    assert not out.exists()
