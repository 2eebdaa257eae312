r"""`swarm-sweep`: every (configuration, seed) trial of an experiment, to one CSV.

The experiment crosses strategies, failure rates, the values of each `--grid KEY=V1,V2,...`
(any Scenario or ControllerParams key) and seeds (`--seeds 0-9,20`; default `--trials N`,
seeds 0..N-1, so that every configuration sees the same initial placements).

Trials run in parallel on local worker processes (default: one per core) or, with
`--scheduler`, on a Dask distributed cluster. Each finished trial is appended to the CSV at
once, with the hash of its full effective configuration (swarm_eval.experiments.results; the hashes'
configurations are in OUT's sidecar `<stem>.configs.json`), so an interrupted sweep loses no
finished trial: a rerun of the same command skips every trial already in the file and runs
only the rest, and a changed configuration is a new trial. A lock on OUT keeps a second sweep
off it. SIGINT (Ctrl-C) and SIGTERM stop the workers and exit 130 / 143; the workers also
exit by themselves within a second of their sweep being killed.

    swarm-sweep --strategies leader,all --failure-rates 0,0.005 --grid weight_leader=1,2 \
        --seeds 0-9 --out results.csv --plot
"""

from __future__ import annotations

import argparse
import fcntl
import itertools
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
from dataclasses import dataclass
from multiprocessing.synchronize import Event as ProcessEvent
from pathlib import Path
from typing import TextIO

from swarm_eval.config import ArgumentParser, load_trial, output_file, split_settings
from swarm_eval.experiments.engine import Trial, TrialResult
from swarm_eval.experiments.results import (
    Key,
    ResultWriter,
    Row,
    config_hash,
    configuration,
    load,
    project_version,
    trial_key,
    write_configs,
)
from swarm_robot.params import STRATEGIES, ControllerParams
from swarm_robot.schema import load_yaml_text
from swarm_world.scenario import ConfigError, Scenario

EXIT_INTERRUPTED = 130
"""Exit code after Ctrl-C (SIGINT); after SIGTERM it is 143, 128 + the signal number."""
EXIT_ORPHANED = 3
"""Exit code of a local worker whose sweep process died."""
EXIT_BUSY = 75
"""Exit code when another sweep holds the lock on --out (EX_TEMPFAIL: try again later)."""
OWN_OPTIONS = {"strategy": "--strategies", "failure_rate": "--failure-rates", "seed": "--seeds"}
"""Scenario keys that have an option of their own instead of --grid."""


class Cancelled(Exception):
    """The sweep was interrupted; this trial stopped before its end."""


class Busy(Exception):
    """Another sweep holds the lock on the results file."""


@dataclass(frozen=True)
class Job:
    """One trial to run: its scenario, controller parameters and configuration hash."""

    scenario: Scenario
    params: ControllerParams
    config: str

    @property
    def key(self) -> Key:
        s = self.scenario
        return self.config, s.strategy, s.robots, s.leaders, s.failure_rate, s.seed


class OutputLock:
    """An exclusive flock on OUT.lock, which names its holder; the kernel releases it when the
    holder dies, however it dies, and the holder removes the file when it is done."""

    def __init__(self, out: Path, command: str) -> None:
        self.path = out.with_name(f"{out.name}.lock")
        self.command = command
        self.fd = -1

    def __enter__(self) -> OutputLock:
        while True:
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError as error:
                holder = os.read(fd, 4096).decode(errors="replace").strip()
                os.close(fd)
                out = self.path.with_suffix("")
                raise Busy(f"{out} is in use by another sweep: {holder}") from error
            try:
                if os.stat(self.path).st_ino == os.fstat(fd).st_ino:
                    break
            except FileNotFoundError:
                pass
            os.close(fd)  # its holder removed the file after we opened it: lock the new one
        os.ftruncate(fd, 0)
        started = time.strftime("%Y-%m-%d %H:%M:%S %Z")
        os.write(fd, f"pid {os.getpid()}, started {started}: {self.command}\n".encode())
        self.fd = fd
        return self

    def __exit__(self, *_: object) -> None:
        self.path.unlink(missing_ok=True)
        os.close(self.fd)


# --- running trials ----------------------------------------------------------------------------

_cancel_event: ProcessEvent | None = None


def _init_local_worker(cancel: ProcessEvent, parent: int) -> None:
    """Local worker setup: signals are the sweep's business (it stops the workers through
    `cancel`); a watchdog ends the worker when the sweep process is gone (SIGKILL)."""
    global _cancel_event
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    _cancel_event = cancel
    threading.Thread(target=_exit_with, args=(parent,), daemon=True).start()


def _exit_with(parent: int, period: float = 0.5) -> None:
    """Exit this process once `parent` is gone (it was re-parented)."""
    while os.getppid() == parent:
        time.sleep(period)
    os._exit(EXIT_ORPHANED)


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
            workers,
            mp_context=context,
            initializer=_init_local_worker,
            initargs=(self.cancel, os.getpid()),
        )
        self.description = f"{workers} local worker process{'es' if workers > 1 else ''}"

    def results(self, jobs: list[Job]) -> Iterator[tuple[Job, TrialResult]]:
        futures = {self.executor.submit(run_local_job, job): job for job in jobs}
        for future in as_completed(futures):
            yield futures[future], future.result()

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

    def results(self, jobs: list[Job]) -> Iterator[tuple[Job, TrialResult]]:
        from dask.distributed import as_completed as dask_as_completed

        self.futures = [
            self.client.submit(run_dask_job, job, self.cancel.name, pure=False) for job in jobs
        ]
        by_key = {future.key: job for future, job in zip(self.futures, jobs, strict=True)}
        for future in dask_as_completed(self.futures):
            yield by_key[future.key], future.result()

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


def seed_list(text: str) -> list[int]:
    """argparse type: seeds as ranges and single seeds, '0-9,20,25-29' (ranges inclusive)."""
    seeds: list[int] = []
    for item in (part.strip() for part in text.split(",")):
        low, dash, high = item.partition("-")
        try:
            first, last = int(low), int(high if dash else low)
        except ValueError:
            first, last = 0, -1
        if not 0 <= first <= last:
            raise argparse.ArgumentTypeError(
                f"seeds are integers >= 0 and ranges A-B with A <= B, e.g. 0-9,20; got {item!r}"
            )
        seeds.extend(range(first, last + 1))
    return list(dict.fromkeys(seeds))


def grid_axis(text: str) -> tuple[str, list]:
    """argparse type: KEY=V1,V2,... with values read as YAML scalars (1.5, true, radial)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not key or not values.strip():
        raise argparse.ArgumentTypeError(f"expected KEY=V1,V2,..., got {text!r}")
    if key in OWN_OPTIONS:
        raise argparse.ArgumentTypeError(f"{key}: use {OWN_OPTIONS[key]} instead of --grid")
    try:
        parsed = [load_yaml_text(v, key) for v in values.split(",") if v.strip()]
    except ConfigError as error:
        raise argparse.ArgumentTypeError(str(error)) from error
    return key, list(dict.fromkeys(parsed))


def parser() -> argparse.ArgumentParser:
    ap = ArgumentParser(
        prog="swarm-sweep",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--strategies",
        type=comma_list(str),
        default=list(STRATEGIES),
        help=f"comma-separated, of {','.join(STRATEGIES)} (default: all of them)",
    )
    ap.add_argument(
        "--failure-rates",
        type=comma_list(float),
        default=[0.0, 0.002, 0.004, 0.006, 0.008, 0.01],
        help="comma-separated probabilities per robot per simulated s (default: 0,0.002,...,0.01)",
    )
    ap.add_argument(
        "--grid",
        type=grid_axis,
        action="append",
        default=[],
        metavar="KEY=V1,V2,...",
        help="also cross these values of a Scenario or controller key (repeatable), "
        "e.g. --grid weight_leader=1,1.5,2 --grid use_density=true,false",
    )
    seeds = ap.add_mutually_exclusive_group()
    seeds.add_argument(
        "--trials", type=positive_int, help="trials per configuration, seeds 0..N-1 (default 10)"
    )
    seeds.add_argument(
        "--seeds", type=seed_list, help="the seeds of every configuration, e.g. 0-9,20,25-29"
    )
    ap.add_argument("--robots", type=int, help="robots per trial (default: config or 400)")
    ap.add_argument("--leaders", type=int, help="leaders per trial (default: config or 5)")
    ap.add_argument("--max-time", type=float, help="simulated s per trial at most")
    ap.add_argument("--config", help="base trial YAML (Scenario keys, optional controller:)")
    ap.add_argument(
        "--out",
        type=Path,
        default=Path("results.csv"),
        help="results CSV, appended to and resumed from (trials are matched by their full "
        "configuration and seed); configurations in its .configs.json (default results.csv)",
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
        help="draw the performance figure (OUT stem .png/.pdf; over the first --grid key if "
        "any) and print the table (grouped by the --grid keys)",
    )
    return ap


def grid_points(args: argparse.Namespace) -> list[dict[str, object]]:
    """Every combination of the --grid values, as KEY: value settings."""
    keys = [key for key, _ in args.grid]
    twice = sorted({key for key in keys if keys.count(key) > 1})
    if twice:
        raise ConfigError(f"--grid {twice[0]}", "given twice")
    given = {"robots": args.robots, "leaders": args.leaders, "max_time": args.max_time}
    both = [key for key in keys if given.get(key) is not None]
    if both:
        raise ConfigError(f"--grid {both[0]}", f"also given as --{both[0].replace('_', '-')}")
    axes = itertools.product(*(values for _, values in args.grid))
    return [dict(zip(keys, values, strict=True)) for values in axes]


def plan(args: argparse.Namespace) -> list[Job]:
    """Every trial of the sweep, seed-major so that early results cover all configurations;
    configurations that coincide (e.g. --grid weight_leader=1,1.0) once."""
    given = {"robots": args.robots, "leaders": args.leaders, "max_time": args.max_time}
    bases = []
    for point in grid_points(args):
        world, controller = split_settings(point)
        for strategy in args.strategies:
            overrides = {**given, **world, "strategy": strategy}
            bases.append(load_trial(args.config, controller=controller, **overrides))
    configs = [
        (scenario.replace(failure_rate=rate), params)
        for scenario, params in bases
        for rate in args.failure_rates
    ]
    hashes = [config_hash(configuration(*config)) for config in configs]
    jobs = {}
    for seed in seeds_of(args):
        for (scenario, params), digest in zip(configs, hashes, strict=True):
            job = Job(scenario.replace(seed=seed), params, digest)
            jobs.setdefault(job.key, job)
    return list(jobs.values())


def seeds_of(args: argparse.Namespace) -> list[int]:
    return args.seeds if args.seeds is not None else list(range(args.trials or 10))


def dimensions(args: argparse.Namespace) -> str:
    """'2 strategies x 2 failure rates x 3 weight_leader x 10 seeds'."""

    def count(n: int, singular: str, plural: str) -> str:
        return f"{n} {singular if n == 1 else plural}"

    factors = [
        count(len(args.strategies), "strategy", "strategies"),
        count(len(args.failure_rates), "failure rate", "failure rates"),
        *(f"{len(values)} {key}" for key, values in args.grid),
        count(len(seeds_of(args)), "seed", "seeds"),
    ]
    return " x ".join(factors)


def open_pool(args: argparse.Namespace, jobs: int) -> LocalPool | DaskPool:
    """The Dask cluster of --scheduler, or local workers (no more than there are jobs)."""
    if args.scheduler:
        return DaskPool(args.scheduler)
    return LocalPool(min(args.workers, jobs))


class StopSignals:
    """While active, SIGINT and SIGTERM raise KeyboardInterrupt in the main thread (even when
    started with SIGINT ignored, e.g. in the background of a script); `code` is then 128 + the
    first signal's number. Later signals are ignored while the sweep stops its workers."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.code = EXIT_INTERRUPTED
        self.previous: dict[int, object] = {}

    def _handle(self, signum: int, _frame: object) -> None:
        for sig in self.SIGNALS:
            signal.signal(sig, signal.SIG_IGN)
        self.code = 128 + signum
        raise KeyboardInterrupt

    def __enter__(self) -> StopSignals:
        self.previous = {sig: signal.signal(sig, self._handle) for sig in self.SIGNALS}
        return self

    def __exit__(self, *_: object) -> None:
        for sig, handler in self.previous.items():
            signal.signal(sig, handler)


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
    configs = len({job.config for job in jobs} | {row["config"] for row in previous})
    log(
        f"{total} trials of {configs} configurations ({dimensions(args)}): "
        f"{len(previous)} already in {args.out}, {len(jobs)} to run on {pool.description}"
    )
    version = project_version()
    writer = ResultWriter(args.out)
    start, cpu_start = time.monotonic(), children_cpu_s()
    progress = Progress(total, previous, args.strategies)
    stop = StopSignals()
    try:
        with stop, progress, pool:
            for job, result in pool.results(jobs):
                writer.write(result, job.config, version)
                progress.add(result)
    except KeyboardInterrupt:
        log(
            f"interrupted: {progress.done} of {total} trials are in {args.out} "
            f"({progress.new} from this run). To resume, run the same command again:\n  "
            + shlex.join(["swarm-sweep", *argv])
        )
        return stop.code
    finally:
        writer.close()
    wall = max(time.monotonic() - start, 1e-9)
    log(
        f"done: {len(jobs)} trials in {clock(wall)} ({3600 * len(jobs) / wall:.0f} trials/h)"
        f"{cpu_summary(pool, len(jobs), children_cpu_s() - cpu_start)}; "
        f"{total} trials of {configs} configurations in {args.out}"
    )
    return 0


def cpu_summary(pool: LocalPool | DaskPool, trials: int, cpu: float) -> str:
    """The local workers' CPU time and trials per core-hour, a speed figure that other load on
    the machine barely changes (Dask workers are not our processes: empty)."""
    if not isinstance(pool, LocalPool) or cpu <= 0:
        return ""
    return f", worker CPU {clock(cpu)} ({3600 * trials / cpu:.0f} trials per core-hour)"


def plot(path: Path, by: list[str]) -> None:
    """The performance figure next to the CSV (over the first grid key, if any, else the
    failure rate) and the summary table on stdout."""
    from swarm_eval.experiments.figures import performance_figure, summary_table

    results = load(path)
    for written in performance_figure(results, path.with_suffix(""), by):
        log(f"wrote {written}")
    print(summary_table(results, by))


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    args = parser().parse_args(argv)
    try:
        jobs = plan(args)
        output_file("--out", args.out)
    except ConfigError as error:
        log(str(error))
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with OutputLock(args.out, shlex.join(["swarm-sweep", *argv])):
            code = sweep(jobs, args, argv)
    except Busy as error:
        log(f"{error}; wait for it to finish or choose another --out")
        return EXIT_BUSY
    if code == 0 and args.plot:
        plot(args.out, [key for key, _ in args.grid])
    return code


def sweep(jobs: list[Job], args: argparse.Namespace, argv: list[str]) -> int:
    """Under the lock: record the configurations, then run every trial not yet in OUT."""
    try:
        results = load(args.out) if args.out.exists() else None
    except (OSError, ValueError) as error:
        log(str(error))
        return 2
    for warning in results.warnings if results else ():
        log(f"warning: {warning}")
    write_configs(args.out, {job.config: configuration(job.scenario, job.params) for job in jobs})
    planned = {job.key for job in jobs}
    previous = [row for row in results.rows if trial_key(row) in planned] if results else []
    done = {trial_key(row) for row in previous}
    todo = [job for job in jobs if job.key not in done]
    if not todo:
        log(f"nothing to do: all {len(jobs)} trials are in {args.out}")
        return 0
    return run(todo, previous, args, argv)


if __name__ == "__main__":
    sys.exit(main())
