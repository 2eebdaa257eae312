"""The recorder writes rosbag2 (MCAP) bags that an independent reader opens, without loss.

Two independent readers check every bag: rosbags (its own CDR and .msg code) and mcap with
mcap-ros2-support (decodes with the schema text stored in the bag). Offline: the bag format
details (definitions, QoS, a written and a truncated file). Online:
one real run (world, two robot processes, evaluator) recorded by two recorders in this
module's own ROS domain; one is stopped with SIGINT at the end, the other killed with SIGKILL
in the middle and its bag recovered with `swarm-bag-recover`.
"""

from __future__ import annotations

import json
import shutil
import signal
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory
from processes import ros_env, start, stop, wait_for_line
from rclpy.serialization import serialize_message
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from std_msgs.msg import String

from swarm_eval.bags import bag as bagfile
from swarm_robot import topics
from swarm_world import markers

pytestmark = pytest.mark.timeout(300)  # the module fixture runs inside the first test

DOMAIN_OFFSET = 37
ROBOTS, LEADERS, MAX_TIME, FAILURE_RATE = 36, 3, 8.0, 0.02
KEPT_TICKS = 60
"""Ground-truth ticks the SIGKILLed recorder must have in complete chunks before the kill."""
DEFAULT_TOPICS = {
    "/clock": "rosgraph_msgs/msg/Clock",
    topics.GROUND_TRUTH: "swarm_msgs/msg/GroundTruth",
    topics.FAILURES: "swarm_msgs/msg/FailureEvent",
    topics.DISCONNECTION: "swarm_msgs/msg/DisconnectionReport",
    topics.MARKERS: "visualization_msgs/msg/MarkerArray",
}


def module_domain(ros_domain_id: int, offset: int) -> int:
    """A domain in 10..99 of a test module's own (session domain shifted by `offset`)."""
    return 10 + (ros_domain_id - 10 + offset) % 90


@dataclass
class RecordedRun:
    bag: Path  # finished with SIGINT
    killed: Path | None  # recorded with all_topics, SIGKILLed mid-run
    result: dict
    recorder_code: int


def record_run(directory: Path, domain: int, kill_one: bool = False) -> RecordedRun:
    """A short real run, recorded from tick 0 (the robots start once the recorders listen)."""
    env = ros_env(domain)
    common = [
        *("-p", f"robots:={ROBOTS}", "-p", f"leaders:={LEADERS}"),
        *("-p", f"max_time:={MAX_TIME}", "-p", f"failure_rate:={FAILURE_RATE}"),
    ]
    bag, killed, result = directory / "bag", directory / "killed", directory / "result.json"
    recorders = {"recorder": start("recorder", ["recorder", "--bag", str(bag)], directory, env)}
    if kill_one:
        argv = ["recorder", "--ros-args", "-p", f"bag:={killed}", "-p", "all_topics:=true"]
        recorders["killed"] = start("killed", argv, directory, env)
    procs = [*recorders.values()]
    try:
        procs.append(start("world", ["world", "--ros-args", *common], directory, env))
        for name in recorders:
            for topic in ("/clock", topics.GROUND_TRUTH):
                wait_for_line(directory / f"{name}.log", f"recording {topic} ", 120)
        half = ROBOTS // 2
        for k, first in enumerate((0, half)):
            argv = ["robots", "--ros-args", "-p", f"first_id:={first}", "-p", f"count:={half}"]
            argv += ["-p", f"leaders:={LEADERS}", "-p", f"process_name:=r{k}"]
            procs.append(start(f"robots_{k}", argv, directory, env))
        argv = ["evaluator", "--ros-args", *common, "-p", f"result_path:={result}"]
        evaluator = start("evaluator", argv, directory, env)
        procs.append(evaluator)
        if kill_one:
            wait_for_line(directory / "world.log", "running", 120)
            mcap = killed / "killed_0.mcap"
            late = {topics.COMMANDS: 0, topics.batch_views("r0"): 0}
            wait_for_complete_messages(mcap, {topics.GROUND_TRUTH: KEPT_TICKS, **late}, 120)
            recorders["killed"].send_signal(signal.SIGKILL)
        assert evaluator.wait(timeout=240) == 0
        time.sleep(0.5)  # the report reaches the recorder (it is latched anyway)
        recorders["recorder"].send_signal(signal.SIGINT)
        code = recorders["recorder"].wait(timeout=20)
    finally:
        stop(procs)
    return RecordedRun(bag, killed if kill_one else None, json.loads(result.read_text()), code)


@pytest.fixture(scope="module")
def run(tmp_path_factory, ros_domain_id) -> RecordedRun:
    directory = tmp_path_factory.mktemp("recorded")
    return record_run(directory, module_domain(ros_domain_id, DOMAIN_OFFSET), kill_one=True)


def metadata(bag: Path) -> dict:
    return yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]


def decoded(bag: Path, topic: str) -> list[tuple[int, object, bytes]]:
    """(log time, message, raw bytes) of one topic, read with rosbags."""
    with AnyReader([bag]) as reader:
        connections = [c for c in reader.connections if c.topic == topic]
        return [
            (t, reader.deserialize(raw, c.msgtype), bytes(raw))
            for c, t, raw in reader.messages(connections=connections)
        ]


def decoded_by_mcap_ros2(bag: Path, topic: str) -> list[object]:
    """The messages of one topic, decoded by mcap-ros2-support from the bag's own schemas."""
    with open(bag / f"{bag.name}_0.mcap", "rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [decoded for _, _, _, decoded in reader.iter_decoded_messages(topics=[topic])]


# --- offline -------------------------------------------------------------------------


def test_dependencies_are_the_fields_rosidl_parses():
    """Constants, comments, bounded strings and arrays are read as rosidl_adapter reads them."""
    text = "\n".join(
        [
            "# geometry_msgs/Pose in a comment is no field",
            "uint8 MODE_FAST=2",
            "string<=8 name",
            "std_msgs/Header header",
            "Broadcast[] heard  # same package, unbounded array",
            "geometry_msgs/Point[<=5] corners",
            "float64[3] gains",
        ]
    )
    assert bagfile.dependencies("swarm_msgs/msg/Probe", text) == [
        "geometry_msgs/Point",
        "std_msgs/Header",
        "swarm_msgs/Broadcast",
    ]


def test_message_definition_is_rosbag2s_concatenation():
    header = bagfile.interface_file("std_msgs/msg/Header", "msg").read_text()
    stamp = bagfile.interface_file("builtin_interfaces/msg/Time", "msg").read_text()
    expected = f"{header}\n{'=' * 80}\nMSG: builtin_interfaces/Time\n{stamp}"
    assert bagfile.message_definition("std_msgs/msg/Header") == expected


@pytest.mark.parametrize("type_name", [*DEFAULT_TOPICS.values(), "swarm_msgs/msg/LocalViewBatch"])
def test_type_hash_matches_the_definition(type_name):
    store = get_typestore(Stores.EMPTY)
    store.register(get_types_from_msg(bagfile.message_definition(type_name), type_name))
    assert bagfile.type_hash(type_name) == store.hash_rihs01(type_name)
    assert bagfile.type_hash(type_name).startswith("RIHS01_")


def test_qos_as_rosbag2_serialises_it():
    assert bagfile.qos_dict(topics.latched(7)) == {
        "history": "keep_last",
        "depth": 7,
        "reliability": "reliable",
        "durability": "transient_local",
        "deadline": {"sec": 0, "nsec": 0},
        "lifespan": {"sec": 0, "nsec": 0},
        "liveliness": "system_default",
        "liveliness_lease_duration": {"sec": 0, "nsec": 0},
        "avoid_ros_namespace_conventions": False,
    }


def write_strings(directory: Path, count: int, chunk_size: int) -> list[bytes]:
    writer = bagfile.BagWriter(directory, chunk_size=chunk_size)
    channel = writer.add_topic("/chatter", "std_msgs/msg/String", [])
    payloads = [serialize_message(String(data=f"message {k} " + "x" * 50)) for k in range(count)]
    for k, data in enumerate(payloads):
        writer.write(channel, 1_000_000_000 + k, 1_000_000_000 + k, data)
    writer.close()
    return payloads


def test_written_bag_reads_back(tmp_path):
    payloads = write_strings(tmp_path / "strings", 50, bagfile.CHUNK_SIZE)
    assert [raw for _, _, raw in decoded(tmp_path / "strings", "/chatter")] == payloads
    info = metadata(tmp_path / "strings")
    assert info["message_count"] == 50
    assert info["duration"]["nanoseconds"] == 49
    assert info["relative_file_paths"] == ["strings_0.mcap"]


def test_truncated_file_recovers_its_complete_chunks(tmp_path):
    payloads = write_strings(tmp_path / "full", 200, chunk_size=1024)
    bag = tmp_path / "cut"
    bag.mkdir()
    data = (tmp_path / "full" / "full_0.mcap").read_bytes()
    (bag / "cut_0.mcap").write_bytes(data[: len(data) // 2])
    result = bagfile.recover(bag)
    assert not result.complete and result.chunks > 1
    recovered = [raw for _, _, raw in decoded(bag, "/chatter")]
    assert 0 < len(recovered) < len(payloads) and recovered == payloads[: len(recovered)]
    assert metadata(bag)["message_count"] == len(recovered)
    assert (bag / "cut_0.mcap.damaged").stat().st_size == len(data) // 2


def truncated_bag(tmp_path: Path, name: str, file_name: str) -> tuple[Path, bytes]:
    """Bag directory `name` holding the first half of a 200-message file as `file_name`."""
    write_strings(tmp_path / "full", 200, chunk_size=1024)
    data = (tmp_path / "full" / "full_0.mcap").read_bytes()[:-5000]
    bag = tmp_path / name
    bag.mkdir()
    (bag / file_name).write_bytes(data)
    return bag, data


def recover_cli(*bags: Path) -> subprocess.CompletedProcess:
    argv = ["swarm-bag-recover", *map(str, bags)]
    return subprocess.run(argv, capture_output=True, text=True, timeout=60)


def test_a_renamed_bag_is_found_from_its_directory(tmp_path):
    bag, _ = truncated_bag(tmp_path, "renamed", "run_0.mcap")
    done = recover_cli(bag)
    assert done.returncode == 0, done.stderr
    assert (bag / "run_0.mcap.damaged").is_file() and not (bag / "run_0.mcap").exists()
    assert metadata(bag)["relative_file_paths"] == ["renamed_0.mcap"]
    assert 0 < len(decoded(bag, "/chatter")) < 200


def test_a_second_recovery_keeps_the_first_original(tmp_path):
    bag, data = truncated_bag(tmp_path, "twice", "twice_0.mcap")
    first, second = bagfile.recover(bag), bagfile.recover(bag)
    assert not first.complete and second.complete and first.messages == second.messages
    assert (bag / "twice_0.mcap.damaged").read_bytes() == data
    assert (bag / "twice_0.mcap.damaged.1").is_file()
    assert metadata(bag)["message_count"] == first.messages


@pytest.mark.parametrize("content", [b"", b"\x89MCAP0\r\n", b"not a bag at all " * 100])
def test_nothing_recoverable_exits_3_and_changes_nothing(tmp_path, content):
    bag = tmp_path / "bad"
    bag.mkdir()
    (bag / "bad_0.mcap").write_bytes(content)
    done = recover_cli(bag)
    assert done.returncode == bagfile.EXIT_NOTHING_RECOVERABLE == 3, done.stderr
    assert "no complete message in bad_0.mcap" in done.stderr
    assert [p.name for p in bag.iterdir()] == ["bad_0.mcap"]
    assert (bag / "bad_0.mcap").read_bytes() == content


def test_a_directory_without_mcap_exits_1(tmp_path):
    (tmp_path / "empty").mkdir()
    done = recover_cli(tmp_path / "empty", tmp_path / "missing")
    assert done.returncode == bagfile.EXIT_NO_BAG == 1
    assert "no .mcap file" in done.stderr and "not a directory" in done.stderr


def test_writer_refuses_a_used_directory(tmp_path):
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "file").write_text("x")
    with pytest.raises(bagfile.BagError):
        bagfile.BagWriter(tmp_path / "used")


# --- a real run ----------------------------------------------------------------------


def test_sigint_finalises_the_bag(run):
    assert run.recorder_code == 0
    info = metadata(run.bag)
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["compression_format"] == "" and info["compression_mode"] == ""
    assert info["relative_file_paths"] == ["bag_0.mcap"]
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert sum(counts.values()) == info["message_count"] == info["files"][0]["message_count"]
    with open(run.bag / "bag_0.mcap", "rb") as stream:
        reader = make_reader(stream)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
    channel_counts = summary.statistics.channel_message_counts
    assert {c.topic: channel_counts.get(i, 0) for i, c in summary.channels.items()} == counts
    assert summary.chunk_indexes and summary.statistics.chunk_count == len(summary.chunk_indexes)
    assert [m.name for m in summary.metadata_indexes] == ["rosbag2"]


def test_topics_types_qos_and_schemas(run):
    info = metadata(run.bag)
    topics_ = {
        t["topic_metadata"]["name"]: t["topic_metadata"] for t in info["topics_with_message_count"]
    }
    assert {name: t["type"] for name, t in topics_.items()} == DEFAULT_TOPICS
    for name, topic in topics_.items():
        assert topic["serialization_format"] == "cdr"
        assert topic["type_description_hash"] == bagfile.type_hash(topic["type"])
        offered = topic["offered_qos_profiles"]
        assert offered and all(q["reliability"] == "reliable" for q in offered), name
    assert topics_[topics.FAILURES]["offered_qos_profiles"][0]["durability"] == "transient_local"
    with open(run.bag / "bag_0.mcap", "rb") as stream:
        summary = make_reader(stream).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    truth = schemas["swarm_msgs/msg/GroundTruth"]
    assert truth.encoding == "ros2msg"
    assert truth.data.decode() == bagfile.message_definition("swarm_msgs/msg/GroundTruth")
    assert "\nMSG: std_msgs/Header\n" in truth.data.decode()
    for channel in summary.channels.values():
        assert channel.message_encoding == "cdr"
        assert set(channel.metadata) == {"offered_qos_profiles", "topic_type_hash"}


def test_every_tick_recorded_and_decoded_as_published(run):
    truths = decoded(run.bag, topics.GROUND_TRUTH)
    ticks = [m.tick for _, m, _ in truths]
    assert ticks == list(range(len(ticks))), "ground truth from tick 0, none lost or repeated"
    assert len(decoded(run.bag, "/clock")) == len(ticks)
    (report,) = [m for _, m, _ in decoded(run.bag, topics.DISCONNECTION)]
    result = run.result
    assert report.tick == result["steps"] <= ticks[-1]
    final = next(m for _, m, _ in truths if m.tick == report.tick)
    assert list(final.ids) == result["ids"]
    np.testing.assert_array_equal(final.x, result["x"])
    np.testing.assert_array_equal(final.y, result["y"])
    for field in ("disconnected", "alive", "steiner_length", "ratio_alive", "ratio_all"):
        assert getattr(report, field) == result[field], field
    assert report.time == result["t_disconnect"]
    assert (report.strategy, report.seed, report.robots) == ("all", 0, ROBOTS)
    assert report.failure_rate == FAILURE_RATE


def test_second_reader_decodes_the_same_run(run):
    """mcap-ros2-support, from the schemas in the bag, reads what rosbags reads."""
    by_rosbags = [m for _, m, _ in decoded(run.bag, topics.GROUND_TRUTH)]
    by_mcap = decoded_by_mcap_ros2(run.bag, topics.GROUND_TRUTH)
    assert [m.tick for m in by_mcap] == [m.tick for m in by_rosbags]
    for ours, theirs in zip(by_mcap, by_rosbags, strict=True):
        assert list(ours.ids) == list(theirs.ids) and list(ours.boundary) == list(theirs.boundary)
        np.testing.assert_array_equal(ours.x, theirs.x)
        np.testing.assert_array_equal(ours.theta, theirs.theta)
        assert ours.header.frame_id == theirs.header.frame_id
    (report,) = decoded_by_mcap_ros2(run.bag, topics.DISCONNECTION)
    assert report.tick == run.result["steps"] and report.strategy == "all"
    assert [(p.x, p.y) for p in report.leader_positions] == [
        (p.x, p.y) for p in decoded(run.bag, topics.DISCONNECTION)[0][1].leader_positions
    ]


def test_failures_match_the_vanished_robots(run):
    report = decoded(run.bag, topics.DISCONNECTION)[0][1]
    failed = {
        int(i)
        for _, m, _ in decoded(run.bag, topics.FAILURES)
        if m.tick <= report.tick
        for i in m.ids
    }
    assert failed, "failure_rate > 0 made robots fail"
    assert failed == set(range(ROBOTS)) - set(run.result["ids"])
    assert len(failed) == ROBOTS - report.alive


def test_time_range_and_timestamps(run):
    info = metadata(run.bag)
    start_ns = info["starting_time"]["nanoseconds_since_epoch"]
    end_ns = start_ns + info["duration"]["nanoseconds"]
    assert abs(start_ns / 1e9 - time.time()) < 600 and end_ns > start_ns
    with open(run.bag / "bag_0.mcap", "rb") as stream:
        messages = [m for _, _, m in make_reader(stream).iter_messages()]
    assert min(m.log_time for m in messages) == start_ns
    assert max(m.log_time for m in messages) == end_ns
    assert all(m.publish_time <= m.log_time for m in messages), "published before received"
    truths = decoded(run.bag, topics.GROUND_TRUTH)
    assert [t for t, _, _ in truths] == sorted(t for t, _, _ in truths)


def complete_chunk_messages(path: Path, topic: str | None = None) -> int:
    """Messages (of `topic`, or all) readable from a (truncated, or still being written) MCAP
    file by streaming, before the damage or the end."""
    count, channels = 0, {}
    try:
        for record in StreamReader(str(path)).records:
            if isinstance(record, Channel):
                channels[record.id] = record.topic
            elif isinstance(record, Message):
                count += topic is None or channels.get(record.channel_id) == topic
    except (McapError, OSError):
        pass
    return count


def wait_for_complete_messages(path: Path, more_than: dict[str, int], timeout: float) -> None:
    """Until complete chunks of the MCAP file being written at `path` hold more messages of
    each topic than `more_than` says (however slowly a loaded machine runs the swarm)."""
    deadline = time.monotonic() + timeout
    while any(complete_chunk_messages(path, t) <= n for t, n in more_than.items()):
        assert time.monotonic() < deadline, f"{path}: not {more_than} in {timeout} s"
        time.sleep(0.5)


def test_sigkill_keeps_complete_chunks_and_recovers(run, tmp_path):
    killed = tmp_path / "killed"
    shutil.copytree(run.killed, killed)
    assert not (killed / "metadata.yaml").exists(), "a killed recorder writes no metadata"
    assert complete_chunk_messages(killed / "killed_0.mcap") > 0
    done = subprocess.run(
        ["swarm-bag-recover", str(killed)], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0, done.stderr
    assert "was truncated" in done.stdout
    info = metadata(killed)
    names = {t["topic_metadata"]["name"] for t in info["topics_with_message_count"]}
    assert set(DEFAULT_TOPICS) - {topics.DISCONNECTION} <= names
    assert topics.COMMANDS in names and topics.batch_views("r0") in names, "all_topics"
    kept = decoded(killed, topics.GROUND_TRUTH)
    full = {m.tick: raw for _, m, raw in decoded(run.bag, topics.GROUND_TRUTH)}
    assert [m.tick for _, m, _ in kept] == list(range(len(kept)))
    assert len(kept) > KEPT_TICKS, "a few seconds of the run survived the kill"
    assert all(raw == full[m.tick] for _, m, raw in kept), "the same bytes as the full bag"
    counts = {
        t["topic_metadata"]["name"]: t["message_count"] for t in info["topics_with_message_count"]
    }
    assert counts[topics.GROUND_TRUTH] == len(kept)


def test_all_topics_records_every_topic_from_tick_0(tmp_path, ros_domain_id):
    """Through swarm-launch with all_topics: the views topics appear only when the robot
    processes join, yet each topic's first recorded message is that of tick 0 (a 1 s graph
    poll recorded /swarm/robots_1/views from tick 46)."""
    bag = tmp_path / "bag"
    domain = module_domain(ros_domain_id, DOMAIN_OFFSET + 1)
    argv = ["swarm-launch", "--robots", "36", "--leaders", "3", "--max-time", "4"]
    argv += ["--bag", str(bag), "--set", "all_topics=true", "--log-dir", str(tmp_path / "logs")]
    done = subprocess.run(
        [*argv, "--domain-id", str(domain)], capture_output=True, text=True, timeout=110
    )
    assert done.returncode == 0, done.stderr
    late = [topics.batch_views("robots_0"), topics.batch_views("robots_1"), topics.COMMANDS]
    for topic in (*late, topics.GROUND_TRUTH):
        assert decoded(bag, topic)[0][1].tick == 0, topic
    clock = decoded(bag, "/clock")[0][1].clock
    assert (clock.sec, clock.nanosec) == (0, 0)


# --- viewing -------------------------------------------------------------------------

LAYOUT = Path(__file__).resolve().parents[1] / "docs" / "foxglove_layout.json"


def layout_panels(node: object) -> list[str]:
    """The panel ids in a Foxglove layout tree (a panel id or {first, second, ...})."""
    if isinstance(node, str):
        return [node]
    return layout_panels(node["first"]) + layout_panels(node["second"])


def test_foxglove_layout_shows_what_the_recorder_records():
    layout = json.loads(LAYOUT.read_text())
    panels = layout_panels(layout["layout"])
    assert sorted(panels) == sorted(layout["configById"])
    three_d = layout["configById"]["3D!swarm"]
    assert three_d["followTf"] == markers.FRAME
    shown = [t for t, c in three_d["topics"].items() if c["visible"]]
    shown += [c["topicPath"] for p, c in layout["configById"].items() if p.startswith("Raw")]
    assert shown == [topics.MARKERS, topics.DISCONNECTION, topics.FAILURES]
    assert set(shown) <= set(DEFAULT_TOPICS), "the recorder records every topic the layout shows"


def test_bag_holds_the_markers_foxglove_draws(run):
    """The recorded markers: robots as spheres, links as lines, in the frame `world`."""
    arrays = decoded_by_mcap_ros2(run.bag, topics.MARKERS)
    assert len(arrays) >= 2, "markers every markers_every ticks"
    truths = {m.tick: m for _, m, _ in decoded(run.bag, topics.GROUND_TRUTH)}
    first = arrays[0]
    robots, links = first.markers
    assert {robots.header.frame_id, links.header.frame_id} == {markers.FRAME}
    assert robots.type == 7 and links.type == 5  # SPHERE_LIST, LINE_LIST
    assert len(robots.points) == ROBOTS == len(truths[0].ids)
    assert [p.x for p in robots.points] == list(truths[0].x)
    assert len(links.points) > 0 and len(links.points) % 2 == 0
