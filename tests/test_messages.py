"""Every swarm_msgs message type survives serialisation and a real publish/subscribe.

Message types are discovered from swarm_msgs/msg/*.msg, so a new message is tested without
touching this file. Every field, nested ones included, is filled with a non-default value;
arrays and sequences get more than one element.
"""

import importlib
import time
from pathlib import Path

import pytest

MSG_DIR = Path(__file__).resolve().parents[1] / "swarm_msgs" / "msg"
MESSAGE_NAMES = sorted(p.stem for p in MSG_DIR.glob("*.msg"))
REQUIRED = {
    "Broadcast",
    "BroadcastBatch",
    "LocalView",
    "LocalViewBatch",
    "RobotCommand",
    "CommandBatch",
    "GroundTruth",
    "FailureEvent",
    "DisconnectionReport",
}
SEQUENCE_LENGTH = 3

INT_BASE = {
    "int8": -100,
    "uint8": 200,
    "int16": -30000,
    "uint16": 60000,
    "int32": -2_000_000_000,
    "uint32": 4_000_000_000,
    "int64": -(2**62),
    "uint64": 2**63,
}


def message_class(name: str):
    return getattr(importlib.import_module("swarm_msgs.msg"), name)


class Filler:
    """Builds messages whose every field differs from its default."""

    def __init__(self):
        self.counter = 0

    def _next(self) -> int:
        self.counter += 1
        return self.counter

    def value(self, slot_type):
        from rosidl_parser import definition as d

        if isinstance(slot_type, d.Array):
            return [self.element(slot_type.value_type, i) for i in range(slot_type.size)]
        if isinstance(slot_type, d.AbstractSequence):
            length = SEQUENCE_LENGTH
            if isinstance(slot_type, d.BoundedSequence):
                length = min(length, slot_type.maximum_size)
            return [self.element(slot_type.value_type, i) for i in range(length)]
        return self.element(slot_type, 0)

    def element(self, slot_type, index: int):
        from rosidl_parser import definition as d

        k = self._next()
        if isinstance(slot_type, d.NamespacedType):
            module = importlib.import_module(".".join(slot_type.namespaces))
            return self.fill(getattr(module, slot_type.name)())
        if isinstance(slot_type, d.AbstractGenericString):
            text = f"value-{k}"
            return text[-slot_type.maximum_size :] if slot_type.has_maximum_size() else text
        if isinstance(slot_type, d.BasicType):
            typename = slot_type.typename
            if typename == "boolean":
                return index % 2 == 0
            if typename == "octet":
                return bytes([150 + k % 50])
            if typename == "char":
                return chr(ord("A") + k % 26)
            if typename in ("float", "double", "long double"):
                # float32 gets exactly representable values; float64 full-precision ones.
                return 0.5 * k + 0.25 if typename == "float" else 3.141592653589793 * k - 1e-7
            return INT_BASE[typename] + (k % 50 if typename in ("int8", "uint8") else k)
        raise TypeError(f"no filler for {slot_type!r}")

    def fill(self, msg):
        for field, slot_type in zip(msg.get_fields_and_field_types(), msg.SLOT_TYPES, strict=True):
            setattr(msg, field, self.value(slot_type))
        return msg


def plain(value):
    """Message -> nested dict of plain Python values, for comparison and readable diffs."""
    if hasattr(value, "get_fields_and_field_types"):
        return {f: plain(getattr(value, f)) for f in value.get_fields_and_field_types()}
    if hasattr(value, "tolist"):  # numpy arrays and array.array
        return value.tolist()
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    return value


def filled(name: str):
    return Filler().fill(message_class(name)())


def test_all_messages_discovered():
    assert REQUIRED <= set(MESSAGE_NAMES), f"missing .msg files: {REQUIRED - set(MESSAGE_NAMES)}"


@pytest.mark.parametrize("name", MESSAGE_NAMES)
def test_filler_sets_every_field(name):
    default = plain(message_class(name)())
    value = plain(filled(name))
    same = [f for f in default if default[f] == value[f]]
    assert not same, f"{name}: fields left at their default: {same}"


@pytest.mark.parametrize("name", MESSAGE_NAMES)
def test_serialisation_round_trip(name):
    from rclpy.serialization import deserialize_message, serialize_message

    msg = filled(name)
    back = deserialize_message(serialize_message(msg), type(msg))
    assert plain(back) == plain(msg)


@pytest.mark.parametrize("name", MESSAGE_NAMES)
def test_publish_subscribe_round_trip(name, rclpy_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    msg = filled(name)
    qos = QoSProfile(
        depth=10, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE
    )
    topic = f"/test_round_trip/{name.lower()}"
    talker = Node(f"talker_{name.lower()}", context=rclpy_context)
    listener = Node(f"listener_{name.lower()}", context=rclpy_context)
    received = []
    listener.create_subscription(type(msg), topic, received.append, qos)
    publisher = talker.create_publisher(type(msg), topic, qos)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(talker)
    executor.add_node(listener)
    try:
        deadline = time.monotonic() + 20.0
        while not received and time.monotonic() < deadline:
            if publisher.get_subscription_count() > 0:
                publisher.publish(msg)
            executor.spin_once(timeout_sec=0.1)
        assert received, f"{name}: nothing received on {topic} within 20 s"
        assert isinstance(received[0], type(msg))
        assert plain(received[0]) == plain(msg)
    finally:
        executor.shutdown()
        talker.destroy_node()
        listener.destroy_node()
