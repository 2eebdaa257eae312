"""Rosbag2 bags in MCAP storage, written the way `ros2 bag record -s mcap` (Jazzy) writes them.

A bag is a directory DIR holding `DIR_0.mcap` and `metadata.yaml`. This module is the pure
Python part of the recorder (swarm_eval.bags.recorder_node) and of the recovery tool; nothing here
needs a running ROS graph.

The MCAP file (https://mcap.dev, profile `ros2`, no compression, 1 MiB chunks with message
indexes and a summary; unlike rosbag2's default, with chunk CRCs, which the recovery checks)
holds, as rosbag2_storage_mcap writes them:

* per message type a Schema named `pkg/msg/Type`, encoding `ros2msg`, whose data is the full
  message definition: the type's installed `.msg` text, then each dependency not yet written
  (depth first, in sorted order, as rosbag2's MessageDefinitionCache does) after a line of 80
  `=` and a line `MSG: <the type name as the field declares it>`, e.g. `MSG: std_msgs/Header`;
* per topic a Channel with message encoding `cdr` and the metadata `offered_qos_profiles` (the
  publishers' QoS as a YAML sequence, metadata version 9 style) and `topic_type_hash`
  (`RIHS01_...`, from the installed `<Type>.json` type description);
* the CDR bytes of each message, exactly as they came off the wire;
* at close, a Metadata record `rosbag2` whose `serialized_metadata` is the YAML of
  metadata.yaml's `rosbag2_bagfile_information`, before the summary and footer.

metadata.yaml is the rosbag2 metadata, version 9 (Jazzy): storage_identifier `mcap`, counts
per topic with their QoS and type hash, the time range, empty compression fields, the file
list, custom_data and ros_distro.

Crash safety: the file is written unbuffered, so every chunk the MCAP writer has finished is
in the operating system's hands at once, and the recorder finishes a chunk at least once per
second (there is no fsync: a power cut may still lose what the OS had not written to disk).
After a SIGKILL, `swarm-bag-recover DIR` rewrites the complete chunks of the bag's MCAP files
(every `*.mcap` in DIR, whatever a copy or rename made of their names) into a valid bag
`DIR_0.mcap` and writes metadata.yaml; each original is kept as `<name>.damaged` (or
`.damaged.1`, ... : an earlier one is never overwritten). A bag with not one complete message
is left as it was and the tool exits 3; a directory without an MCAP file exits 1.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import mcap
import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_share_directory
from mcap.exceptions import McapError
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap.writer import CompressionType, Writer
from rosidl_adapter.parser import parse_message_string

METADATA_VERSION = 9
"""rosbag2 metadata version written by Jazzy (QoS profiles as YAML sequences)."""
STORAGE_ID = "mcap"
PROFILE = "ros2"
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"
CHUNK_SIZE = 1024 * 1024
"""bytes of uncompressed records per chunk: at most this much is lost on a hard kill."""
LIBRARY = f"swarm_eval recorder (python mcap {mcap.__version__})"
SEPARATOR = "=" * 80
DAMAGED_SUFFIX = ".damaged"

_TYPE_NAME = re.compile(r"^([a-zA-Z][a-zA-Z0-9_]*)/((?:msg|srv)/)?([a-zA-Z][a-zA-Z0-9_]*)$")


class BagError(RuntimeError):
    """A bag cannot be written or recovered, or a message type is not installed."""


class NothingRecoverable(BagError):
    """A bag's files hold not one complete message (empty, garbage, or cut before a chunk)."""


# --- message definitions -------------------------------------------------------------


def _split_type(type_name: str) -> tuple[str, str, str]:
    """('pkg', 'msg', 'Type') from 'pkg/msg/Type' or 'pkg/Type'."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise BagError(f"not a ROS 2 type name: {type_name!r}")
    package, namespace, name = match.groups()
    return package, (namespace or "msg/").rstrip("/"), name


def interface_file(type_name: str, extension: str) -> Path:
    """The installed `<prefix>/share/<pkg>/msg/<Type>.<extension>` of a type (ament index)."""
    package, namespace, name = _split_type(type_name)
    try:
        share = Path(get_package_share_directory(package))
    except PackageNotFoundError as error:
        raise BagError(f"package {package!r} of {type_name} is not installed") from error
    path = share / namespace / f"{name}.{extension}"
    if not path.is_file():
        raise BagError(f"{type_name}: no {path}")
    return path


def dependencies(type_name: str, text: str) -> list[str]:
    """The non-primitive field types `pkg/Type` of a type's .msg text, sorted (as rosbag2),
    as rosidl_adapter's parser reads the fields (constants and comments are no fields)."""
    package, _, name = _split_type(type_name)
    spec = parse_message_string(package, name, text)
    return sorted(
        {f"{f.type.pkg_name}/{f.type.type}" for f in spec.fields if not f.type.is_primitive_type()}
    )


def message_definition(type_name: str) -> str:
    """The full `ros2msg` definition of a type, as rosbag2 stores it in an MCAP schema."""
    seen: set[str] = set()

    def expand(name: str) -> str:
        text = interface_file(name, "msg").read_text()
        result = text
        for dependency in dependencies(name, text):
            if dependency not in seen:
                seen.add(dependency)
                result += f"\n{SEPARATOR}\nMSG: {dependency}\n" + expand(dependency)
        return result

    return expand(type_name)


def type_hash(type_name: str) -> str:
    """The type's RIHS01 hash from its installed type description (`<Type>.json`)."""
    package, namespace, name = _split_type(type_name)
    full = f"{package}/{namespace}/{name}"
    description = json.loads(interface_file(type_name, "json").read_text())
    for entry in description.get("type_hashes", []):
        if entry.get("type_name") == full:
            return entry["hash_string"]
    raise BagError(f"{full}: no type hash in its type description")


# --- QoS -----------------------------------------------------------------------------


def _rmw_time(nanoseconds: int) -> dict[str, int]:
    return {"sec": nanoseconds // 1_000_000_000, "nsec": nanoseconds % 1_000_000_000}


def qos_dict(profile: Any) -> dict[str, Any]:
    """A QoS profile (rclpy.qos.QoSProfile or alike) as rosbag2 serialises it (version 9)."""
    return {
        "history": profile.history.name.lower(),
        "depth": int(profile.depth),
        "reliability": profile.reliability.name.lower(),
        "durability": profile.durability.name.lower(),
        "deadline": _rmw_time(profile.deadline.nanoseconds),
        "lifespan": _rmw_time(profile.lifespan.nanoseconds),
        "liveliness": profile.liveliness.name.lower(),
        "liveliness_lease_duration": _rmw_time(profile.liveliness_lease_duration.nanoseconds),
        "avoid_ros_namespace_conventions": bool(profile.avoid_ros_namespace_conventions),
    }


class _Dumper(yaml.SafeDumper):
    """Block style, keys in insertion order, no anchors for repeated values (as yaml-cpp)."""

    def ignore_aliases(self, data: object) -> bool:
        return True


def _dump(data: object) -> str:
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, default_flow_style=False)


# --- writing -------------------------------------------------------------------------


class _WriteThrough:
    """A binary file without a user-space buffer: each write goes to the OS at once.

    The MCAP writer keeps the open chunk in memory and writes whole records, so with this
    stream a killed process leaves every finished chunk complete in the file.
    """

    def __init__(self, path: Path) -> None:
        self._raw = open(path, "xb", buffering=0)  # closed by close()

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            view = view[self._raw.write(view) :]
        return len(data)

    def tell(self) -> int:
        return self._raw.tell()

    def flush(self) -> None:
        """Nothing is buffered here."""

    def close(self) -> None:
        self._raw.close()


@dataclass
class Topic:
    """A recorded topic: its channel and what metadata.yaml says about it."""

    name: str
    type: str
    offered_qos_profiles: list[dict[str, Any]]
    type_description_hash: str
    channel_id: int
    message_count: int = 0


def bag_file_name(directory: Path) -> str:
    """`DIR_0.mcap`, the storage file of bag DIR (rosbag2's naming)."""
    return f"{directory.name}_0.mcap"


class BagWriter:
    """Writes one bag directory; `close()` finishes the MCAP file and writes metadata.yaml."""

    def __init__(
        self, directory: str | Path, chunk_size: int = CHUNK_SIZE, reuse: bool = False
    ) -> None:
        """Start the bag; an existing non-empty DIR is refused unless `reuse` (the storage file
        itself is never overwritten)."""
        self.directory = Path(directory)
        if not reuse and self.directory.exists() and any(self.directory.iterdir()):
            raise BagError(f"bag directory {self.directory} exists and is not empty")
        self.directory.mkdir(parents=True, exist_ok=True)
        self.path = self.directory / bag_file_name(self.directory)
        self._stream = _WriteThrough(self.path)
        self._writer = Writer(self._stream, chunk_size=chunk_size, compression=CompressionType.NONE)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._schemas: dict[str, int] = {}
        self.topics: dict[str, Topic] = {}
        self._by_channel: dict[int, Topic] = {}
        self.start_ns: int | None = None
        self.end_ns: int | None = None
        self.closed = False

    def add_topic(
        self,
        name: str,
        type_name: str,
        offered_qos_profiles: list[dict[str, Any]],
        definition: str | None = None,
        description_hash: str | None = None,
    ) -> int:
        """Register a topic; returns its channel id. Definition and hash default to installed."""
        if name in self.topics:
            raise BagError(f"topic {name} already in the bag")
        if type_name not in self._schemas:
            text = message_definition(type_name) if definition is None else definition
            self._schemas[type_name] = self._writer.register_schema(
                name=type_name, encoding=SCHEMA_ENCODING, data=text.encode()
            )
        digest = type_hash(type_name) if description_hash is None else description_hash
        channel_id = self._writer.register_channel(
            topic=name,
            message_encoding=MESSAGE_ENCODING,
            schema_id=self._schemas[type_name],
            metadata={
                "offered_qos_profiles": _dump(offered_qos_profiles),
                "topic_type_hash": digest,
            },
        )
        topic = Topic(name, type_name, offered_qos_profiles, digest, channel_id)
        self.topics[name] = topic
        self._by_channel[channel_id] = topic
        return channel_id

    def write(self, channel_id: int, log_time: int, publish_time: int, data: bytes) -> None:
        """One serialized message; times in ns since the epoch."""
        self._writer.add_message(channel_id, log_time, data, publish_time)
        self._by_channel[channel_id].message_count += 1
        if self.start_ns is None or log_time < self.start_ns:
            self.start_ns = log_time
        if self.end_ns is None or log_time > self.end_ns:
            self.end_ns = log_time

    def flush(self) -> None:
        """Finish the open chunk (if it holds messages) and hand it to the OS."""
        self._writer.flush()

    @property
    def message_count(self) -> int:
        return sum(t.message_count for t in self.topics.values())

    def metadata(self) -> dict[str, Any]:
        """`rosbag2_bagfile_information` of this bag, in rosbag2's key order."""
        start = self.start_ns or 0
        duration = {"nanoseconds": (self.end_ns or 0) - start}
        starting_time = {"nanoseconds_since_epoch": start}
        name = self.path.name
        return {
            "version": METADATA_VERSION,
            "storage_identifier": STORAGE_ID,
            "duration": duration,
            "starting_time": starting_time,
            "message_count": self.message_count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": MESSAGE_ENCODING,
                        "offered_qos_profiles": t.offered_qos_profiles,
                        "type_description_hash": t.type_description_hash,
                    },
                    "message_count": t.message_count,
                }
                for t in self.topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [name],
            "files": [
                {
                    "path": name,
                    "starting_time": starting_time,
                    "duration": duration,
                    "message_count": self.message_count,
                }
            ],
            "custom_data": None,
            "ros_distro": os.environ.get("ROS_DISTRO", "jazzy"),
        }

    def abandon(self) -> None:
        """Close and delete the storage file without finishing it (no metadata.yaml)."""
        self.closed = True
        self._stream.close()
        self.path.unlink()

    def close(self) -> None:
        """Write the rosbag2 metadata record, summary and footer, then metadata.yaml."""
        if self.closed:
            return
        self.closed = True
        info = self.metadata()
        self._writer.add_metadata("rosbag2", {"serialized_metadata": _dump(info)})
        self._writer.finish()
        self._stream.close()
        write_metadata(self.directory, info)


def write_metadata(directory: Path, info: dict[str, Any]) -> None:
    """metadata.yaml, replaced atomically."""
    temporary = directory / "metadata.yaml.tmp"
    temporary.write_text(_dump({"rosbag2_bagfile_information": info}))
    temporary.replace(directory / "metadata.yaml")


# --- recovery ------------------------------------------------------------------------


@dataclass
class Recovery:
    """What `recover` salvaged."""

    chunks: int
    messages: int
    topics: int
    complete: bool  # the file had its footer: nothing was lost


class _Copier:
    """Copies schemas, channels and messages of a damaged file into a BagWriter."""

    def __init__(self, out: BagWriter) -> None:
        self.out = out
        self.schemas: dict[int, Schema] = {}
        self.channels: dict[int, int] = {}  # old channel id -> new

    def next_file(self) -> None:
        """Schema and channel ids are per file; topics (by name) are shared."""
        self.schemas.clear()
        self.channels.clear()

    def copy(self, record: object) -> None:
        if isinstance(record, Schema):
            self.schemas.setdefault(record.id, record)
        elif isinstance(record, Channel) and record.topic in self.out.topics:
            self.channels[record.id] = self.out.topics[record.topic].channel_id
        elif isinstance(record, Channel):
            schema = self.schemas[record.schema_id]
            self.channels[record.id] = self.out.add_topic(
                record.topic,
                schema.name,
                yaml.safe_load(record.metadata.get("offered_qos_profiles", "")) or [],
                definition=schema.data.decode(),
                description_hash=record.metadata.get("topic_type_hash", ""),
            )
        elif isinstance(record, Message):
            channel = self.channels[record.channel_id]
            self.out.write(channel, record.log_time, record.publish_time, record.data)


def _copy_readable(stream: IO[bytes], copier: _Copier) -> tuple[int, bool]:
    """Copy records up to the first damage; (complete chunks copied, footer reached).

    A chunk is parsed and checked (CRC) as a whole before any of its records is copied.
    """
    chunks = 0
    try:
        for record in StreamReader(stream, emit_chunks=True, validate_crcs=True).records:
            inner = (
                breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
            )
            chunks += isinstance(record, Chunk)
            for item in inner:
                copier.copy(item)
    except (McapError, ValueError, EOFError) as error:
        print(f"swarm-bag-recover: {type(error).__name__} at the end: {error}", file=sys.stderr)
        return chunks, False
    return chunks, True


def storage_files(directory: Path) -> list[Path]:
    """The MCAP files of bag DIR, whatever they are called (a renamed or copied bag keeps its
    old file names); BagError if there is none."""
    if not directory.is_dir():
        raise BagError(f"{directory}: not a directory")
    found = sorted(p for p in directory.glob("*.mcap") if p.is_file())
    if not found:
        raise BagError(f"{directory}: no .mcap file (not a bag directory?)")
    return found


def set_aside(path: Path) -> Path:
    """Rename `path` to the first free `<name>.damaged`, `<name>.damaged.1`, ...: an earlier
    original is never overwritten."""
    for k in range(1000):
        suffix = DAMAGED_SUFFIX if k == 0 else f"{DAMAGED_SUFFIX}.{k}"
        target = path.with_name(path.name + suffix)
        if not target.exists():
            path.rename(target)
            return target
    raise BagError(f"{path}: too many {DAMAGED_SUFFIX} copies beside it")


def recover(directory: str | Path) -> Recovery:
    """Rewrite the readable chunks of every MCAP file of bag DIR into one valid bag.

    Each original file is set aside as `<name>.damaged` (never overwriting an earlier one); the
    new `DIR_0.mcap` holds every message of the complete chunks with their channels, schemas,
    QoS and type hashes, and metadata.yaml is written from it. When not one message is
    readable, the originals are put back, nothing else changes, and NothingRecoverable says
    why.
    """
    directory = Path(directory)
    sources = storage_files(directory)
    originals = {set_aside(path): path for path in sources}
    metadata = directory / "metadata.yaml"
    kept_metadata = set_aside(metadata) if metadata.is_file() else None
    out = BagWriter(directory, reuse=True)
    copier = _Copier(out)
    chunks, complete = 0, True
    for damaged in originals:
        copier.next_file()
        with open(damaged, "rb") as stream:
            read, whole = _copy_readable(stream, copier)
        chunks, complete = chunks + read, complete and whole
    if out.message_count == 0:
        out.abandon()
        for damaged, path in originals.items():
            damaged.rename(path)
        if kept_metadata is not None:
            kept_metadata.rename(metadata)
        names = ", ".join(p.name for p in sources)
        raise NothingRecoverable(f"{directory}: no complete message in {names}; left as it was")
    out.close()
    return Recovery(chunks, out.message_count, len(out.topics), complete)


EXIT_NO_BAG = 1
"""swarm-bag-recover: a directory without an MCAP file, or one that cannot be read or written."""
EXIT_NOTHING_RECOVERABLE = 3
"""swarm-bag-recover: a bag whose files hold not one complete message (empty or garbage)."""


def main(argv: list[str] | None = None) -> int:
    """`swarm-bag-recover DIR...`: make bags readable again after a hard kill. Exit 0 when every
    bag was recovered, 3 when one held nothing recoverable, 1 when one is not a bag."""
    parser = argparse.ArgumentParser(prog="swarm-bag-recover", description=main.__doc__)
    parser.add_argument("bags", nargs="+", type=Path, help="bag directories")
    args = parser.parse_args(argv)
    status = 0
    for bag in args.bags:
        try:
            result = recover(bag)
        except NothingRecoverable as error:
            print(f"swarm-bag-recover: {error}", file=sys.stderr)
            status = max(status, EXIT_NOTHING_RECOVERABLE)
            continue
        except (BagError, OSError) as error:
            print(f"swarm-bag-recover: {bag}: {error}", file=sys.stderr)
            status = max(status, EXIT_NO_BAG)
            continue
        state = "was complete" if result.complete else "was truncated"
        print(
            f"{bag}: {state}; kept {result.messages} messages on {result.topics} topics "
            f"from {result.chunks} chunks (originals set aside as *{DAMAGED_SUFFIX})"
        )
    return status


if __name__ == "__main__":
    sys.exit(main())
