"""`swarm-sweep`: the paper's experiment, every (strategy, failure rate, seed) trial, to one CSV.

Trials run in parallel on local worker processes (default: one per core) or, with
`--scheduler`, on a Dask distributed cluster. Each finished trial is appended to the CSV at
once (one row of `TrialResult` fields), so an interrupted sweep loses no finished trial: a
rerun of the same command skips every (strategy, failure_rate, seed, robots, leaders) already
in the file and runs only the rest. The seed of trial k of every cell is k, so all strategies
and failure rates see the same initial placements.

    swarm-sweep --strategies base,leader,all --failure-rates 0,0.002,0.004,0.006,0.008,0.01 \
        --trials 20 --out results.csv --plot
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import os
import resource
import shlex
import shutil
import signal
import statistics
import sys
import threading
import time
import uuid
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, fields
from multiprocessing.synchronize import Event as ProcessEvent
from pathlib import Path
from typing import Any, TextIO, get_type_hints

from swarm_eval.config import ArgumentParser, load_trial, output_file
from swarm_eval.engine import Trial, TrialResult
from swarm_robot.params import ControllerParams
from swarm_world.scenario import ConfigError, Scenario

COLUMNS = tuple(f.name for f in fields(TrialResult))
"""The CSV header: the TrialResult fields in order."""

_PARSERS: dict[object, Callable[[str], Any]] = {
    str: str,
    int: int,
    float: float,
    bool: {"True": True, "False": False}.__getitem__,
    float | None: lambda text: float(text) if text else None,
}
_CONVERT = {name: _PARSERS[hint] for name, hint in get_type_hints(TrialResult).items()}

Key = tuple[str, float, int, int, int]
"""What identifies a trial in the CSV: strategy, failure_rate, seed, robots, leaders."""

Row = dict[str, Any]
"""A parsed CSV row: TrialResult field names to typed values."""

EXIT_INTERRUPTED = 130


class Cancelled(Exception):
    """The sweep was interrupted; this trial stopped before its end."""


@dataclass(frozen=True)
class Job:
    """One trial to run: its scenario and controller parameters."""

    scenario: Scenario
    params: ControllerParams

    @property
    def key(self) -> Key:
        s = self.scenario
        return s.strategy, s.failure_rate, s.seed, s.robots, s.leaders


def row_key(row: Row) -> Key:
    """The key of a parsed CSV row."""
    return row["strategy"], row["failure_rate"], row["seed"], row["robots"], row["leaders"]


# --- the results file ------------------------------------------------------------------------


def read_results(path: str | Path) -> list[Row]:
    """The rows of a sweep CSV, typed like TrialResult; ValueError if it is not one."""
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        if tuple(reader.fieldnames or ()) != COLUMNS:
            raise ValueError(f"{path}: header is not the sweep's ({','.join(COLUMNS)})")
        try:
            return [{k: _CONVERT[k](v) for k, v in row.items()} for row in reader]
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"{path}: line {reader.line_num} is malformed ({error!r})") from error


def prepare_output(path: Path) -> list[Row]:
    """The rows already in `path` (none if new); drops an incomplete last line first."""
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        return []
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        log(f"dropping the incomplete last line of {path}")
        with open(path, "r+b") as f:
            f.truncate(data.rfind(b"\n") + 1)
    return read_results(path) if path.stat().st_size else []


class ResultWriter:
    """Appends one row per trial and flushes it to disk at once; the header if the file is new."""

    def __init__(self, path: Path) -> None:
        self.file = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.file, COLUMNS, lineterminator="\n")
        if self.file.tell() == 0:
            self.writer.writeheader()
            self.file.flush()

    def write(self, result: TrialResult) -> None:
        self.writer.writerow(asdict(result))
        self.file.flush()

    def close(self) -> None:
        self.file.close()


# --- running trials ----------------------------------------------------------------------------

_cancel_event: ProcessEvent | None = None


def _init_local_worker(cancel: ProcessEvent) -> None:
    """Local worker setup: Ctrl-C is the parent's business; the parent's stop flag."""
    global _cancel_event
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _cancel_event = cancel


def _check_local_cancel(_trial: Trial) -> None:
    if _cancel_event is not None and _cancel_event.is_set():
        raise Cancelled


def run_local_job(job: Job) -> TrialResult:
    """Run one trial in a local worker process, stopping early if the sweep is cancelled."""
    return Trial(job.scenario, job.params).run(on_tick=_check_local_cancel)


class DaskCancelCheck:
    """on_tick hook on a Dask worker: polls the sweep's cancel Event once per wall second."""

    def __init__(self, event_name: str) -> None:
        self.event_name = event_name
        self.next_check = 0.0

    def __call__(self, _trial: Trial) -> None:
        now = time.monotonic()
        if now < self.next_check:
            return
        self.next_check = now + 1.0
        from dask.distributed import Event

        if Event(self.event_name).is_set():
            raise Cancelled


def run_dask_job(job: Job, cancel_event: str) -> TrialResult:
    """Run one trial on a Dask worker, stopping early if the sweep is cancelled."""
    return Trial(job.scenario, job.params).run(on_tick=DaskCancelCheck(cancel_event))


class LocalPool:
    """Trials on local worker processes; on an exception (Ctrl-C) running trials stop early."""

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context("spawn")
        self.cancel = context.Event()
        self.executor = ProcessPoolExecutor(
            workers, mp_context=context, initializer=_init_local_worker, initargs=(self.cancel,)
        )
        self.description = f"{workers} local worker process{'es' if workers > 1 else ''}"

    def results(self, jobs: list[Job]) -> Iterator[TrialResult]:
        futures = [self.executor.submit(run_local_job, job) for job in jobs]
        for future in as_completed(futures):
            yield future.result()

    def __enter__(self) -> LocalPool:
        return self

    def __exit__(self, exc_type: type | None, *_: object) -> None:
        if exc_type is not None:
            self.cancel.set()
        self.executor.shutdown(wait=True, cancel_futures=True)


class DaskPool:
    """Trials on a Dask distributed cluster; on an exception (Ctrl-C) they are cancelled."""

    def __init__(self, address: str) -> None:
        from dask.distributed import Client, Event

        self.client = Client(address, timeout="10s")
        self.cancel = Event(f"swarm-sweep-cancel-{uuid.uuid4().hex}", client=self.client)
        self.futures: list = []
        threads = sum(self.client.nthreads().values())
        self.description = f"the Dask cluster at {address} ({threads} worker threads)"

    def results(self, jobs: list[Job]) -> Iterator[TrialResult]:
        from dask.distributed import as_completed as dask_as_completed

        self.futures = [
            self.client.submit(run_dask_job, job, self.cancel.name, pure=False) for job in jobs
        ]
        for future in dask_as_completed(self.futures):
            yield future.result()

    def __enter__(self) -> DaskPool:
        return self

    def __exit__(self, exc_type: type | None, *_: object) -> None:
        if exc_type is not None:
            self.cancel.set()
            self.client.cancel(self.futures)
        self.client.close()


# --- progress on stderr ------------------------------------------------------------------------


def children_cpu_s() -> float:
    """CPU time (user + system) of this process's finished child processes, s."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def log(message: str) -> None:
    print(f"swarm-sweep: {message}", file=sys.stderr, flush=True)


def clock(seconds: float) -> str:
    """h:mm:ss."""
    minutes, s = divmod(int(round(seconds)), 60)
    return f"{minutes // 60}:{minutes % 60:02d}:{s:02d}"


class Progress:
    """done/total, ETA and the median ratio_all per strategy, on stderr.

    On a terminal the line is redrawn in place (on every finished trial and once a second),
    otherwise a plain line is printed every `plain_interval` seconds.
    """

    def __init__(
        self,
        total: int,
        previous: list[Row],
        strategies: list[str],
        stream: TextIO = sys.stderr,
        plain_interval: float = 10.0,
    ) -> None:
        self.total = total
        self.done = len(previous)
        self.new = 0
        self.ratios: dict[str, list[float]] = {s: [] for s in strategies}
        for row in previous:
            self.ratios[row["strategy"]].append(row["ratio_all"])
        self.stream = stream
        self.tty = stream.isatty()
        self.interval = 1.0 if self.tty else plain_interval
        self.start = time.monotonic()
        self.lock = threading.Lock()
        self.stopped = threading.Event()
        self.ticker = threading.Thread(target=self._tick, daemon=True)

    def __enter__(self) -> Progress:
        self.ticker.start()
        return self

    def __exit__(self, *_: object) -> None:
        self.stopped.set()
        self.ticker.join()
        if self.tty:
            with self.lock:
                self.stream.write("\n")

    def add(self, result: TrialResult) -> None:
        with self.lock:
            self.done += 1
            self.new += 1
            self.ratios[result.strategy].append(result.ratio_all)
            if self.tty:
                self._draw()

    def _tick(self) -> None:
        while not self.stopped.wait(self.interval):
            with self.lock:
                self._draw()

    def line(self) -> str:
        elapsed = time.monotonic() - self.start
        eta = (self.total - self.done) * elapsed / self.new if self.new else None
        medians = " ".join(
            f"{s} {statistics.median(r):.3f}" if r else f"{s} -" for s, r in self.ratios.items()
        )
        return (
            f"{self.done}/{self.total} ({100 * self.done / self.total:.0f}%) "
            f"elapsed {clock(elapsed)} ETA {clock(eta) if eta is not None else '?'} | "
            f"median ratio_all: {medians}"
        )

    def _draw(self) -> None:
        if self.tty:
            filled = 20 * self.done // self.total
            line = f"[{'#' * filled}{'.' * (20 - filled)}] {self.line()}"
            width = shutil.get_terminal_size().columns - 1
            self.stream.write(f"\r{line[:width]}\x1b[K")
        else:
            self.stream.write(f"swarm-sweep: {self.line()}\n")
        self.stream.flush()


# --- the command -------------------------------------------------------------------------------


def comma_list(kind: type) -> Callable[[str], list]:
    """argparse type: a non-empty comma-separated list of `kind`, duplicates dropped."""

    def parse(text: str) -> list:
        try:
            items = [kind(item.strip()) for item in text.split(",") if item.strip()]
        except ValueError as error:
            raise argparse.ArgumentTypeError(f"not a list of {kind.__name__}: {text!r}") from error
        if not items:
            raise argparse.ArgumentTypeError("empty list")
        return list(dict.fromkeys(items))

    return parse


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(
        prog="swarm-sweep",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--strategies",
        type=comma_list(str),
        default=["base", "leader", "all"],
        help="comma-separated, of base,leader,all (default: all three)",
    )
    ap.add_argument(
        "--failure-rates",
        type=comma_list(float),
        default=[0.0, 0.002, 0.004, 0.006, 0.008, 0.01],
        help="comma-separated probabilities per robot per simulated s (default: 0,0.002,...,0.01)",
    )
    ap.add_argument(
        "--trials", type=positive_int, default=10, help="trials per cell, seeds 0..N-1 (default 10)"
    )
    ap.add_argument("--robots", type=int, help="robots per trial (default: config or 400)")
    ap.add_argument("--leaders", type=int, help="leaders per trial (default: config or 5)")
    ap.add_argument("--max-time", type=float, help="simulated s per trial at most")
    ap.add_argument("--config", help="base trial YAML (Scenario keys, optional controller:)")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("results.csv"),
        help="results CSV, appended to and resumed from: trials are matched by "
        "strategy, failure_rate, seed, robots and leaders, so use a new file "
        "for other settings (default results.csv)",
    )
    ap.add_argument(
        "--workers",
        type=positive_int,
        default=os.cpu_count() or 1,
        help="local worker processes (default: all cores)",
    )
    ap.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on this Dask scheduler (e.g. tcp://127.0.0.1:8786) instead",
    )
    ap.add_argument(
        "--plot",
        action="store_true",
        help="draw the performance figure (OUT stem .png/.pdf) and print the table",
    )
    return ap


def plan(args: argparse.Namespace) -> list[Job]:
    """Every trial of the sweep, seed-major so that early results cover all cells."""
    bases = {
        s: load_trial(
            args.config,
            strategy=s,
            robots=args.robots,
            leaders=args.leaders,
            max_time=args.max_time,
        )
        for s in args.strategies
    }
    return [
        Job(scenario.replace(failure_rate=rate, seed=seed), params)
        for seed in range(args.trials)
        for rate in args.failure_rates
        for scenario, params in bases.values()
    ]


def open_pool(args: argparse.Namespace, jobs: int) -> LocalPool | DaskPool:
    """The Dask cluster of --scheduler, or local workers (no more than there are jobs)."""
    if args.scheduler:
        return DaskPool(args.scheduler)
    return LocalPool(min(args.workers, jobs))


def run(jobs: list[Job], previous: list[Row], args: argparse.Namespace, argv: list[str]) -> int:
    """Run the jobs not yet in the results file, appending each result as it comes."""
    total = len(jobs) + len(previous)
    try:
        pool = open_pool(args, len(jobs))
    except ValueError as error:
        log(f"--scheduler: {error}")
        return 2
    except OSError as error:
        log(f"cannot reach the Dask scheduler {args.scheduler}: {error}")
        return 1
    log(
        f"{total} trials ({len(args.strategies)} strategies x {len(args.failure_rates)} "
        f"failure rates x {args.trials} seeds): {len(previous)} already in {args.out}, "
        f"{len(jobs)} to run on {pool.description}"
    )
    writer = ResultWriter(args.out)
    start, cpu_start = time.monotonic(), children_cpu_s()
    progress = Progress(total, previous, args.strategies)
    # Ctrl-C even when started with SIGINT ignored (e.g. in the background of a script).
    handler = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with progress, pool:
            for result in pool.results(jobs):
                writer.write(result)
                progress.add(result)
    except KeyboardInterrupt:
        log(
            f"interrupted: {progress.done} of {total} trials are in {args.out} "
            f"({progress.new} from this run). To resume, run the same command again:\n  "
            + shlex.join(["swarm-sweep", *argv])
        )
        return EXIT_INTERRUPTED
    finally:
        signal.signal(signal.SIGINT, handler)
        writer.close()
    wall = max(time.monotonic() - start, 1e-9)
    log(
        f"done: {len(jobs)} trials in {clock(wall)} ({3600 * len(jobs) / wall:.0f} trials/h)"
        f"{cpu_summary(pool, len(jobs), children_cpu_s() - cpu_start)}; {total} in {args.out}"
    )
    return 0


def cpu_summary(pool: LocalPool | DaskPool, trials: int, cpu: float) -> str:
    """The local workers' CPU time and trials per core-hour, a speed figure that other load on
    the machine barely changes (Dask workers are not our processes: empty)."""
    if not isinstance(pool, LocalPool) or cpu <= 0:
        return ""
    return f", worker CPU {clock(cpu)} ({3600 * trials / cpu:.0f} trials per core-hour)"


def plot(path: Path) -> None:
    """The performance figure next to the CSV and the summary table on stdout."""
    from swarm_eval.figures import performance_figure, summary_table

    for written in performance_figure(path, path.with_suffix("")):
        log(f"wrote {written}")
    print(summary_table(path))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = parser().parse_args(argv)
    try:
        jobs = plan(args)
        previous = prepare_output(output_file("--out", args.out))
    except (ConfigError, ValueError) as error:
        print(f"swarm-sweep: {error}", file=sys.stderr)
        return 2
    keys = {job.key for job in jobs}
    previous = [row for row in previous if row_key(row) in keys]
    done = {row_key(row) for row in previous}
    todo = [job for job in jobs if job.key not in done]
    if todo:
        code = run(todo, previous, args, argv)
        if code:
            return code
    else:
        log(f"nothing to do: all {len(jobs)} trials are in {args.out}")
    if args.plot:
        plot(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
