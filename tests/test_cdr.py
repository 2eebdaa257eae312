"""The topics' own CDR codec against rclpy's serialization, and the per-robot wire.

swarm_robot.cdr reads and writes many serialized messages at once; whatever rclpy writes it
must read, whatever it writes rclpy must read back to the same message (strings, sequences of
Points and Markers inside a MarkerArray included), and a malformed message must spoil only
itself. wire's per-robot views and commands built on it must carry a robot's view and
decision bit for bit (the batch messages: tests/test_faults.py, tests/test_system.py).
"""

from __future__ import annotations

import array
from dataclasses import fields

import numpy as np
import pytest
from builtin_interfaces.msg import Time
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker, MarkerArray

from swarm_eval.config import load_trial
from swarm_eval.experiments.engine import Trial
from swarm_msgs.msg import RobotCommand
from swarm_robot import cdr, controller, wire
from swarm_robot.local_view import Broadcast
from swarm_world import markers
from swarm_world.sensing.medium import select

LEADERS = 3


def random_view(rng: np.random.Generator, links: int, frame: str = "") -> wire.LocalViewMsg:
    msg = wire.LocalViewMsg()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(rng.integers(1e6)), 7
    msg.header.frame_id = frame
    msg.tick, msg.id, msg.leader = int(rng.integers(2**40)), int(rng.integers(400)), -1
    msg.odometry.linear.x, msg.odometry.angular.z = rng.normal(size=2).tolist()
    msg.leader_command.y = float(rng.normal())
    msg.neighbour_ids = array.array("I", rng.integers(0, 400, links).tolist())
    for name in ("rel_x", "rel_y", "rel_heading"):
        setattr(msg, name, array.array("d", rng.normal(size=links).tolist()))
    heard = msg.heard
    heard.header.frame_id = frame[::-1]
    heard.leaders, heard.id = LEADERS, msg.neighbour_ids
    for name, dtype in wire.FIELD_DTYPES.items():
        size = links * int(np.prod(wire.row_shape(name, LEADERS)))
        if dtype.kind == "b":
            setattr(heard, name, (rng.random(size) < 0.5).tolist())
        elif dtype.kind == "i":
            setattr(heard, name, array.array("i", rng.integers(-5, 2**31 - 1, size).tolist()))
        else:
            setattr(heard, name, array.array("d", rng.normal(size=size).tolist()))
    return msg


def random_command(rng: np.random.Generator) -> RobotCommand:
    msg = RobotCommand(tick=int(rng.integers(2**40)), id=int(rng.integers(400)))
    msg.cmd_vel.linear.x, msg.cmd_vel.linear.y = rng.normal(size=2).tolist()
    b = msg.broadcast
    b.velocity, b.command = rng.normal(size=2), rng.normal(size=2)
    b.boundary, b.thickness, b.demand = True, 4, float(rng.random())
    b.leader_hops = array.array("i", rng.integers(0, 9, LEADERS).tolist())
    b.leader_velocity = array.array("d", rng.normal(size=2 * LEADERS).tolist())
    b.leader_direction = array.array("d", rng.normal(size=2 * LEADERS).tolist())
    b.help = array.array("d", rng.random(LEADERS).tolist())
    return msg


@pytest.fixture(scope="module")
def views() -> list[wire.LocalViewMsg]:
    rng = np.random.default_rng(0)
    frames = ["", "", "a", "odd frame", ""]
    return [random_view(rng, links, frames[k % 5]) for k, links in enumerate([0, 1, 2, 7, 30, 3])]


def test_decode_reads_what_rclpy_writes(views):
    d = cdr.decode(wire.LocalViewMsg, [serialize_message(m) for m in views])
    assert d.ok.all()
    assert d.fields["tick"].tolist() == [m.tick for m in views]
    assert d.fields["odometry.angular.z"].tolist() == [m.odometry.angular.z for m in views]
    assert d.lengths["rel_x"].tolist() == [len(m.rel_x) for m in views]
    for path in ("rel_heading", "heard.leader_velocity", "heard.boundary", "heard.thickness"):
        parent, name = path.split(".") if "." in path else (None, path)
        expected = [v for m in views for v in getattr(m.heard if parent else m, name)]
        assert d.fields[path].tolist() == list(expected), path


def test_encode_writes_what_rclpy_reads(views):
    d = cdr.decode(wire.LocalViewMsg, [serialize_message(m) for m in views])
    again = cdr.encode(wire.LocalViewMsg, len(views), d.fields, d.lengths)
    for msg, raw in zip(views, again, strict=True):
        assert deserialize_message(raw, wire.LocalViewMsg) == msg, "frame ids (strings) too"
    rng = np.random.default_rng(1)
    commands = [random_command(rng) for _ in range(4)]
    d = cdr.decode(RobotCommand, [serialize_message(m) for m in commands])
    assert d.ok.all()
    again = cdr.encode(RobotCommand, len(commands), d.fields, d.lengths)
    assert [deserialize_message(raw, RobotCommand) for raw in again] == commands
    assert cdr.peek(RobotCommand, again[2], ("tick", "id")) == (commands[2].tick, commands[2].id)
    raw = serialize_message(views[3])
    expected = (views[3].tick, views[3].odometry.angular.z)
    assert cdr.peek(wire.LocalViewMsg, raw, ("tick", "odometry.angular.z")) == expected


def test_a_malformed_message_spoils_only_itself(views):
    good = [serialize_message(m) for m in views]
    big_endian = b"\x00\x00\x00\x00" + good[2][4:]
    counts_past_end = good[4][:-40]
    raws = [good[0], good[1][:9], b"", big_endian, counts_past_end, good[5]]
    d = cdr.decode(wire.LocalViewMsg, raws)
    assert d.ok.tolist() == [True, False, False, False, False, True]
    assert d.lengths["rel_x"].tolist() == [0, 0, 0, 0, 0, 3]
    assert d.fields["rel_x"].tolist() == list(views[5].rel_x)
    assert d.fields["tick"].tolist() == [views[0].tick, 0, 0, 0, 0, views[5].tick]
    with pytest.raises(ValueError):
        cdr.peek(wire.LocalViewMsg, good[0][:12], ("tick",))


def test_one_message_is_read_and_written_as_in_a_batch_of_one(views):
    """decode_one and encode_one (the batch topics' path, straight from and into the bytes)
    give the bytes and fields of decode and encode, which rclpy reads back, and decode_one
    refuses what decode refuses."""
    for msg in views:
        raw = serialize_message(msg)
        one, batch = cdr.decode_one(wire.LocalViewMsg, raw), cdr.decode(wire.LocalViewMsg, [raw])
        assert one.keys() == batch.fields.keys()
        for path, values in batch.fields.items():
            assert one[path].shape == values.shape and one[path].dtype == values.dtype, path
            np.testing.assert_array_equal(one[path], values, err_msg=path)
        flat = {p: v.reshape(-1) if v.ndim > 1 else v for p, v in one.items()}
        again = cdr.encode_one(wire.LocalViewMsg, flat)
        assert [again] == cdr.encode(wire.LocalViewMsg, 1, batch.fields, batch.lengths)
        assert deserialize_message(again, wire.LocalViewMsg) == msg
    good = serialize_message(views[4])
    for bad in (good[:9], b"", b"\x00\x00\x00\x00" + good[4:], good[:-40]):
        assert cdr.decode_one(wire.LocalViewMsg, bad) is None
    raw = serialize_message(random_command(np.random.default_rng(2)))  # fixed arrays of 2
    one, batch = cdr.decode_one(RobotCommand, raw), cdr.decode(RobotCommand, [raw])
    for path, values in batch.fields.items():
        np.testing.assert_array_equal(one[path], values, err_msg=path)
        assert one[path].shape == values.shape, path


def test_per_robot_views_and_commands_carry_the_decision_bit_for_bit():
    """Robots 0, 2, 4, ... of a realistic swarm, through their serialized views, decide as
    they do in the whole batch, and their serialized commands carry exactly that."""
    scenario, params = load_trial(None, strategy="stretch", robots=60, leaders=LEADERS, seed=1)
    trial = Trial(scenario, params)
    for _ in range(200):
        trial.step()
    view = trial.medium.views(trial.world.sense(), trial.broadcasts, trial.tick)
    whole = controller.step(view, params)
    rows = np.arange(0, view.robots, 2)
    part = select(view, rows)
    decoded, errors = wire.robot_views_from_raw(wire.robot_views_to_raw(rows, part), LEADERS)
    assert not any(errors)
    decision = controller.step(wire.robot_views_batch(decoded, part.own), params)
    raws = wire.robot_commands_to_raw(trial.tick, rows, decision.command, decision.broadcast)
    ids, command, said, errors = wire.robot_commands_from_raw(raws, LEADERS)
    assert not any(errors) and ids.tolist() == rows.tolist()
    assert np.array_equal(command, whole.command[rows])
    for f in fields(Broadcast):
        expected = getattr(whole.broadcast, f.name)[rows]
        assert np.array_equal(getattr(said, f.name), expected, equal_nan=True), f.name
    assert wire.command_sender(raws[1]) == (trial.tick, 2)


def test_per_robot_messages_for_other_leader_counts_are_named_and_dropped():
    rng = np.random.default_rng(2)
    views = [random_view(rng, 2), random_view(rng, 3)]
    views[1].heard.leaders = LEADERS + 1
    _, errors = wire.robot_views_from_raw([serialize_message(m) for m in views], LEADERS)
    assert errors[0] == "" and "heard.leaders: 4, expected 3" in errors[1]
    commands = [random_command(rng), random_command(rng)]
    commands[0].broadcast.help = array.array("d", [0.0])
    raws = [serialize_message(m) for m in commands]
    ids, _, said, errors = wire.robot_commands_from_raw(raws, LEADERS)
    assert "broadcast.help: 1 values for 3 leaders" in errors[0] and errors[1] == ""
    assert ids.tolist() == [commands[1].id] and len(said) == 1


def test_markers_are_the_marker_array_rviz_reads():
    """The serialized markers (sequences of Points and ColorRGBAs inside a sequence of
    Markers) read back through rclpy as the MarkerArray made of message objects."""
    scenario, params = load_trial(None, robots=40, leaders=LEADERS, seed=2)
    trial = Trial(scenario, params)
    for _ in range(50):
        trial.step()
    trial.world.sense()
    truth, (receiver, sender) = trial.world.ground_truth(), trial.world.true_links
    boundary = trial.broadcasts.large_boundary[truth.ids]
    raw = markers.swarm_markers(truth, (receiver, sender), boundary, Time(sec=3, nanosec=9), 0.05)
    robots, links = deserialize_message(raw, MarkerArray).markers
    assert (robots.header.frame_id, robots.header.stamp.sec, robots.ns) == ("world", 3, "robots")
    assert robots.type == Marker.SPHERE_LIST and robots.pose.orientation.w == 1.0
    assert [(p.x, p.y, p.z) for p in robots.points] == [(x, y, 0.0) for x, y in truth.positions]
    colours = [(c.r, c.g, c.b, c.a) for c in robots.colors]
    expected = [
        markers.BLUE if robot in truth.leader_ids else markers.ORANGE if edge else markers.GREY
        for robot, edge in zip(truth.ids, boundary, strict=True)
    ]
    np.testing.assert_array_equal(np.float32(colours), np.float32(expected))
    assert links.type == Marker.LINE_LIST and links.scale.x == 0.01
    ends = [(p.x, p.y) for p in links.points]
    once = receiver < sender
    assert ends[0::2] == [tuple(truth.positions[k]) for k in receiver[once]]
    assert ends[1::2] == [tuple(truth.positions[k]) for k in sender[once]]
    again = cdr.decode(Marker, [serialize_message(robots)])
    assert again.lengths["points"].tolist() == [len(truth.ids)]
    np.testing.assert_array_equal(again.fields["points"].reshape(-1, 3)[:, :2], truth.positions)
