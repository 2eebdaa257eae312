"""The results of a sweep: one CSV row per trial, and a sidecar of the configurations behind them.

A row holds every `TrialResult` field (the columns follow the dataclass, in its order), then
`config`, a hash of the trial's full effective configuration except its seed (every Scenario
key and every ControllerParams value), and `version`, the project version that ran it. The
sidecar `<stem>.configs.json` next to the CSV maps each hash to that configuration:

    {"3f2a...": {"scenario": {"robots": 400, ..., "strategy": "all"},
                 "controller": {"radio_range": 1.2, ..., "warmup_ticks": 100}}}

A trial is identified by its key: configuration hash, strategy, robots, leaders, failure rate
and seed. Rows written before provenance existed have no `config` column; they are read with
configuration unknown (None) and a warning, and never match a configured trial.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import os
import subprocess
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields
from importlib import metadata
from pathlib import Path
from typing import Any, get_args, get_type_hints

from swarm_eval.experiments.engine import TrialResult
from swarm_robot.params import STRATEGIES, ControllerParams
from swarm_world.scenario import Scenario

PROVENANCE = ("config", "version")
COLUMNS = (*(f.name for f in fields(TrialResult)), *PROVENANCE)
"""The CSV header: the TrialResult fields in order, then the provenance columns."""
IDENTITY = ("strategy", "robots", "leaders", "failure_rate", "seed")
"""TrialResult fields that every results CSV has, old or new."""

Row = dict[str, Any]
"""A parsed CSV row: column names to typed values (None where the cell is empty)."""
Key = tuple[str | None, str, int, int, float, int]
"""What identifies a trial: config hash, strategy, robots, leaders, failure_rate, seed."""
Configuration = dict[str, dict[str, Any]]
"""{"scenario": Scenario keys except seed, "controller": ControllerParams fields}."""

_PARSERS: dict[object, Callable[[str], Any]] = {
    int: int,
    float: float,
    bool: {"True": True, "False": False}.__getitem__,
}


def _parser(hint: object) -> Callable[[str], Any]:
    """How to read a cell of a field typed `hint` (X | None reads as X; other types as text)."""
    kinds = [kind for kind in get_args(hint) or (hint,) if kind is not type(None)]
    return _PARSERS.get(kinds[0], str) if len(kinds) == 1 else str


_CONVERT = {name: _parser(hint) for name, hint in get_type_hints(TrialResult).items()}


def configuration(scenario: Scenario, params: ControllerParams) -> Configuration:
    """The full effective configuration of a trial, without its seed."""
    world = scenario.to_dict()
    del world["seed"]
    return {"scenario": world, "controller": asdict(params)}


def config_hash(config: Configuration) -> str:
    """16 hex digits of the SHA-256 of the configuration as canonical JSON."""
    text = json.dumps(config, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def trial_key(row: Row) -> Key:
    return (
        row["config"],
        row["strategy"],
        row["robots"],
        row["leaders"],
        row["failure_rate"],
        row["seed"],
    )


def project_version() -> str:
    """`git describe --always --dirty` of the source tree, else the package version."""
    try:
        done = subprocess.run(
            ["git", "describe", "--always", "--dirty", "--tags"],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if done.returncode == 0 and done.stdout.strip():
            return done.stdout.strip()
    except (OSError, subprocess.TimeoutExpired):
        pass
    try:
        return metadata.version("swarm_eval")
    except metadata.PackageNotFoundError:
        return "unknown"


def sidecar_path(csv_path: str | Path) -> Path:
    """results.csv -> results.configs.json."""
    return Path(csv_path).with_suffix(".configs.json")


def read_configs(csv_path: str | Path) -> dict[str, Configuration]:
    """The sidecar of a results CSV: hash -> configuration (empty if there is none)."""
    path = sidecar_path(csv_path)
    if not path.exists():
        return {}
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as error:
        raise ValueError(f"{path}: unreadable ({error})") from error
    if not isinstance(data, dict):
        raise ValueError(f"{path}: not a mapping of configuration hashes")
    return data


def write_configs(csv_path: str | Path, configs: dict[str, Configuration]) -> None:
    """Add configurations to the sidecar (replaced atomically, earlier entries kept)."""
    path = sidecar_path(csv_path)
    merged = {**read_configs(csv_path), **configs}
    temporary = path.with_name(f".{path.name}.{os.getpid()}")
    temporary.write_text(json.dumps(merged, indent=1, sort_keys=True) + "\n")
    os.replace(temporary, path)


@dataclass
class Results:
    """The rows of a results CSV, its sidecar, and what was wrong with them."""

    rows: list[Row]
    configs: dict[str, Configuration]
    warnings: list[str] = field(default_factory=list)
    header: tuple[str, ...] = COLUMNS

    def setting(self, row: Row, key: str) -> Any:
        """A configuration value of a row: its column, else from its configuration (a
        Scenario key first, then a controller key); None if unknown."""
        if key in row:
            return row[key]
        config = self.configs.get(row["config"] or "")
        if config is None:
            return None
        for part in ("scenario", "controller"):
            if key in config[part]:
                return config[part][key]
        return None


def complete_lines(text: str) -> tuple[str, bool]:
    """The text up to its last newline, and whether anything after it was dropped."""
    end = text.rfind("\n") + 1
    return text[:end], end < len(text)


def parse_row(raw: dict[str, str]) -> Row:
    """Typed values; empty cells (columns the writer did not have) are None."""
    return {k: _CONVERT.get(k, str)(v) if v != "" else None for k, v in raw.items()}


def load(path: str | Path) -> Results:
    """Read a results CSV and its sidecar.

    Any header with the identity columns is read: columns are typed by TrialResult's fields,
    missing ones are None. An incomplete last line (a row being written) is ignored, rows of
    one trial key after the first are dropped, each with a warning. ValueError if the file is
    not a results CSV.
    """
    text, partial = complete_lines(Path(path).read_text())
    reader = csv.DictReader(io.StringIO(text))
    header = tuple(reader.fieldnames or ())
    missing = [name for name in IDENTITY if name not in header]
    if missing:
        raise ValueError(f"{path}: not a swarm-sweep results CSV (no column {missing[0]})")
    warnings = [f"{path}: ignoring the incomplete last line"] if partial else []
    rows, seen, duplicates = [], set(), 0
    for raw in reader:
        try:
            row = {name: None for name in COLUMNS} | parse_row(raw)
        except (KeyError, TypeError, ValueError) as error:
            raise ValueError(f"{path}: line {reader.line_num} is malformed ({error!r})") from error
        key = trial_key(row)
        if key in seen:
            duplicates += 1
            continue
        seen.add(key)
        rows.append(row)
    if duplicates:
        warnings.append(f"{path}: dropped {duplicates} duplicate rows (same trial key)")
    if "config" not in header:
        warnings.append(
            f"{path}: no config column (written before provenance): {len(rows)} rows are "
            "read as configuration unknown and match no configured trial"
        )
    return Results(rows, read_configs(path), warnings, header)


def combined(parts: list[Results]) -> Results:
    """The rows of several results files as one (e.g. the paper's strategies and ours, swept
    into files of their own): rows in order, sidecars merged, warnings kept."""
    rows = [row for part in parts for row in part.rows]
    configs = {key: value for part in parts for key, value in part.configs.items()}
    return Results(rows, configs, [w for part in parts for w in part.warnings])


class ResultWriter:
    """Appends one row per trial and flushes it to disk at once; the header if the file is new.

    A file with another header (an older TrialResult, no provenance columns) is rewritten
    first under the current one, its rows kept, their new columns empty.
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        if path.exists():
            self._upgrade()
        self.file = open(path, "a", newline="")
        self.writer = csv.DictWriter(self.file, COLUMNS, lineterminator="\n")
        if self.file.tell() == 0:
            self.writer.writeheader()
            self.file.flush()

    def _upgrade(self) -> None:
        text, _ = complete_lines(self.path.read_text())
        reader = csv.DictReader(io.StringIO(text))
        if tuple(reader.fieldnames or COLUMNS) == COLUMNS:
            if len(text) < self.path.stat().st_size:
                with open(self.path, "r+b") as f:
                    f.truncate(len(text.encode()))
            return
        temporary = self.path.with_name(f".{self.path.name}.{os.getpid()}")
        with open(temporary, "w", newline="") as f:
            writer = csv.DictWriter(f, COLUMNS, lineterminator="\n", extrasaction="ignore")
            writer.writeheader()
            writer.writerows(reader)
        os.replace(temporary, self.path)

    def write(self, result: TrialResult, config: str, version: str) -> None:
        self.writer.writerow({**asdict(result), "config": config, "version": version})
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def order(value: Any) -> tuple:
    """Sort key for configuration values of mixed types: strategies in STRATEGIES order,
    numbers ascending, None last."""
    if value is None:
        return (3,)
    if isinstance(value, str) and value in STRATEGIES:
        return (0, STRATEGIES.index(value))
    if isinstance(value, int | float) and not isinstance(value, bool):
        return (1, value)
    return (2, str(value))


def group(results: Results, axes: list[str]) -> dict[tuple, list[Row]]:
    """Rows grouped by their values of the configuration keys `axes`, groups sorted."""
    groups: dict[tuple, list[Row]] = {}
    for row in results.rows:
        groups.setdefault(tuple(results.setting(row, axis) for axis in axes), []).append(row)
    return dict(sorted(groups.items(), key=lambda item: [order(v) for v in item[0]]))


def differing_keys(results: Results, rows: list[Row]) -> list[str]:
    """The configuration keys whose values differ between these rows (seed aside)."""
    configs = [results.configs.get(row["config"] or "") for row in rows]
    known = [c for c in configs if c is not None]
    keys = {key for c in known for part in c.values() for key in part}
    return sorted(key for key in keys if len({repr(results.setting(r, key)) for r in rows}) > 1)
