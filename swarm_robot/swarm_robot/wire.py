"""Conversion between the numpy types of the rules and the swarm_msgs messages.

One place knows the wire layout: per-robot rows flattened row-major, with the row width of
each Broadcast field (1, 2, L or 2L). Robot nodes, world nodes and the recorder all convert
here. Malformed messages raise `WireError`; callers drop them and count.
"""

from __future__ import annotations

import array
import math
from dataclasses import fields
from itertools import chain

import numpy as np

from swarm_msgs.msg import (
    BroadcastBatch,
    CommandBatch,
    LocalViewBatch,
    RobotCommand,
)
from swarm_msgs.msg import (
    LocalView as LocalViewMsg,
)
from swarm_robot.local_view import Broadcast, Heard, LocalView

TYPECODES = {"f": "d", "i": "i", "u": "I"}
"""array.array type code per numpy dtype kind (float64, int32, uint32)."""

FIELD_DTYPES = {f.name: getattr(Broadcast.initial(1, 1), f.name).dtype for f in fields(Broadcast)}
"""numpy dtype of each Broadcast field, as the rules make them."""


class WireError(ValueError):
    """A message whose arrays do not have the lengths its header implies."""


def packed(values: np.ndarray, dtype: type) -> array.array | list[bool]:
    """A numpy array as the fast input of a message's sequence field."""
    flat = np.ascontiguousarray(values, dtype=dtype).ravel()
    if flat.dtype == bool:
        return flat.tolist()
    return array.array(TYPECODES[flat.dtype.kind], flat.tobytes())


def unpacked(values: object, dtype: type, count: int, name: str) -> np.ndarray:
    """A message's sequence field as a numpy array of `count` elements (a view if possible)."""
    out = (
        np.frombuffer(values, dtype=dtype)
        if isinstance(values, array.array)
        else np.asarray(values, dtype=dtype)
    )
    if out.size != count:
        raise WireError(f"{name}: {out.size} values, expected {count}")
    return out


def row_shape(name: str, leaders: int) -> tuple[int, ...]:
    """Shape of one robot's row of a Broadcast field."""
    return {
        "velocity": (2,),
        "command": (2,),
        "leader_hops": (leaders,),
        "leader_velocity": (leaders, 2),
        "leader_direction": (leaders, 2),
        "help": (leaders,),
    }.get(name, ())


def broadcast_to_msg(
    ids: np.ndarray, b: Broadcast, msg: BroadcastBatch | None = None
) -> BroadcastBatch:
    """The broadcasts of robots `ids` (n,) as one BroadcastBatch."""
    msg = msg or BroadcastBatch()
    msg.leaders = b.leaders
    msg.id = packed(ids, np.uint32)
    for name, dtype in FIELD_DTYPES.items():
        setattr(msg, name, packed(getattr(b, name), dtype))
    return msg


def broadcast_from_msg(msg: BroadcastBatch) -> tuple[np.ndarray, Broadcast]:
    """(ids (n,), Broadcast) from a BroadcastBatch; WireError if an array is off."""
    ids = np.asarray(msg.id, dtype=np.int64)
    n, leaders = ids.size, int(msg.leaders)
    columns = {}
    for name, dtype in FIELD_DTYPES.items():
        shape = (n, *row_shape(name, leaders))
        columns[name] = unpacked(getattr(msg, name), dtype, int(np.prod(shape)), name).reshape(
            shape
        )
    return ids, Broadcast(**columns)


def view_to_msg(
    ids: np.ndarray,
    view: LocalView,
    heard_ids: np.ndarray,
    heard_row: np.ndarray,
    heard: Broadcast,
    stamp: object = None,
) -> LocalViewBatch:
    """Local views of robots `ids` for the wire: `heard` holds each distinct neighbour's
    broadcast once, `heard_row` (E,) names the row each link hears (`view.heard` is unused)."""
    msg = LocalViewBatch()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.tick = int(view.tick)
    msg.ids = packed(ids, np.uint32)
    msg.velocity = packed(view.velocity, np.float64)
    msg.omega = packed(view.omega, np.float64)
    msg.leader = packed(view.leader, np.int32)
    msg.leader_command = packed(view.leader_command, np.float64)
    msg.edge_robot = packed(view.edge_robot, np.uint32)
    msg.neighbour_ids = packed(view.neighbour_id, np.uint32)
    msg.rel_x = packed(view.rel_pos[:, 0], np.float64)
    msg.rel_y = packed(view.rel_pos[:, 1], np.float64)
    msg.rel_heading = packed(view.rel_heading, np.float64)
    msg.heard_row = packed(heard_row, np.uint32)
    broadcast_to_msg(heard_ids, heard, msg.heard)
    return msg


def view_from_msg(msg: LocalViewBatch, own: Broadcast) -> tuple[np.ndarray, LocalView]:
    """(ids (B,), LocalView) from a LocalViewBatch; `own` is the robots' own last broadcast."""
    ids = np.asarray(msg.ids, dtype=np.int64)
    b = ids.size
    e = len(msg.neighbour_ids)
    _, heard = broadcast_from_msg(msg.heard)
    heard_row = unpacked(msg.heard_row, np.uint32, e, "heard_row").astype(np.int64)
    edge_robot = unpacked(msg.edge_robot, np.uint32, e, "edge_robot").astype(np.int64)
    if e and (
        heard_row.max() >= len(heard) or edge_robot.max() >= b or np.any(np.diff(edge_robot) < 0)
    ):
        raise WireError("edge_robot or heard_row out of range or not ascending")
    view = LocalView(
        velocity=unpacked(msg.velocity, np.float64, 2 * b, "velocity").reshape(b, 2),
        omega=unpacked(msg.omega, np.float64, b, "omega"),
        leader=unpacked(msg.leader, np.int32, b, "leader").astype(np.int64),
        leader_command=unpacked(msg.leader_command, np.float64, 2 * b, "leader_command").reshape(
            b, 2
        ),
        own=own,
        edge_robot=edge_robot,
        neighbour_id=unpacked(msg.neighbour_ids, np.uint32, e, "neighbour_ids").astype(np.int64),
        rel_pos=np.column_stack(
            (
                unpacked(msg.rel_x, np.float64, e, "rel_x"),
                unpacked(msg.rel_y, np.float64, e, "rel_y"),
            )
        ),
        rel_heading=unpacked(msg.rel_heading, np.float64, e, "rel_heading"),
        heard=Heard(heard, heard_row),
        tick=int(msg.tick),
    )
    return ids, view


def commands_to_msg(
    tick: int, ids: np.ndarray, command: np.ndarray, b: Broadcast, stamp: object = None
) -> CommandBatch:
    """The decisions of robots `ids` for `tick` as one CommandBatch."""
    msg = CommandBatch()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.tick = int(tick)
    msg.ids = packed(ids, np.uint32)
    msg.cmd_vel = packed(command, np.float64)
    broadcast_to_msg(ids, b, msg.broadcast)
    return msg


def commands_from_msg(msg: CommandBatch) -> tuple[np.ndarray, np.ndarray, Broadcast]:
    """(ids (n,), command (n, 2) m/s body frame, Broadcast) from a CommandBatch."""
    ids = np.asarray(msg.ids, dtype=np.int64)
    command = unpacked(msg.cmd_vel, np.float64, 2 * ids.size, "cmd_vel").reshape(-1, 2)
    sent, b = broadcast_from_msg(msg.broadcast)
    if not np.array_equal(sent, ids):
        raise WireError("broadcast ids differ from command ids")
    return ids, command, b


def _joined(arrays: object, dtype: type) -> np.ndarray:
    """The arrays (array.array fields of several messages) one after the other, writable."""
    return np.frombuffer(bytearray(b"".join(arrays)), dtype=dtype)


def _row_size(name: str, leaders: int) -> int:
    return math.prod(row_shape(name, leaders))


def _check_broadcasts(msg: BroadcastBatch, n: int, leaders: int) -> None:
    """WireError unless `msg` holds n rows of broadcasts for `leaders` leaders."""
    if msg.leaders != leaders:
        raise WireError(f"heard: broadcasts for {msg.leaders} leaders, expected {leaders}")
    if len(msg.id) != n:
        raise WireError(f"heard: {len(msg.id)} rows for {n} neighbours")
    for name in FIELD_DTYPES:
        if len(getattr(msg, name)) != n * _row_size(name, leaders):
            raise WireError(f"heard.{name}: {len(getattr(msg, name))} values for {n} rows")


def check_robot_view(msg: LocalViewMsg, leaders: int) -> None:
    """WireError unless the LocalView message's arrays agree with its neighbour count and
    its broadcasts are for `leaders` leaders."""
    e = len(msg.neighbour_ids)
    for name in ("rel_x", "rel_y", "rel_heading"):
        if len(getattr(msg, name)) != e:
            raise WireError(f"{name}: {len(getattr(msg, name))} values for {e} neighbours")
    _check_broadcasts(msg.heard, e, leaders)


def robot_views_from_msgs(msgs: list[LocalViewMsg], own: Broadcast) -> LocalView:
    """The LocalView messages of one tick (each passed `check_robot_view`) as one batch of
    views, robot k's from msgs[k]; `own` (len(msgs) rows) are their last broadcasts."""
    counts = np.array([len(m.neighbour_ids) for m in msgs], np.int64)
    links = int(counts.sum())
    heard = [m.heard for m in msgs]
    columns = {}
    for name, dtype in FIELD_DTYPES.items():
        shape = (links, *row_shape(name, own.leaders))
        if dtype.kind == "b":
            values = chain.from_iterable(getattr(h, name) for h in heard)
            columns[name] = np.fromiter(values, bool, links)
        else:
            columns[name] = _joined((getattr(h, name) for h in heard), dtype).reshape(shape)
    return LocalView(
        velocity=np.array([(m.odometry.linear.x, m.odometry.linear.y) for m in msgs]),
        omega=np.array([m.odometry.angular.z for m in msgs]),
        leader=np.array([m.leader for m in msgs], np.int64),
        leader_command=np.array([(m.leader_command.x, m.leader_command.y) for m in msgs]),
        own=own,
        edge_robot=np.repeat(np.arange(len(msgs)), counts),
        neighbour_id=_joined((m.neighbour_ids for m in msgs), np.uint32).astype(np.int64),
        rel_pos=np.column_stack(
            (
                _joined((m.rel_x for m in msgs), np.float64),
                _joined((m.rel_y for m in msgs), np.float64),
            )
        ),
        rel_heading=_joined((m.rel_heading for m in msgs), np.float64),
        heard=Broadcast(**columns),
        tick=int(msgs[0].tick),
    )


def robot_views_to_msgs(
    ids: np.ndarray, view: LocalView, msgs: list[LocalViewMsg], stamp: object = None
) -> None:
    """Fill msgs[k] (reused from tick to tick) with the view of robot ids[k], row k of
    `view`, whose links are ascending by robot."""
    starts = np.searchsorted(view.edge_robot, np.arange(view.robots + 1)).tolist()
    heard = {name: getattr(view.heard, name) for name in FIELD_DTYPES}
    links = {
        "neighbour_ids": np.ascontiguousarray(view.neighbour_id, np.uint32),
        "rel_x": np.ascontiguousarray(view.rel_pos[:, 0]),
        "rel_y": np.ascontiguousarray(view.rel_pos[:, 1]),
        "rel_heading": np.ascontiguousarray(view.rel_heading, np.float64),
    }
    velocity, omega = view.velocity.tolist(), view.omega.tolist()
    leader, leader_command = view.leader.tolist(), view.leader_command.tolist()
    for k, (robot, msg) in enumerate(zip(ids.tolist(), msgs, strict=True)):
        a, b = starts[k], starts[k + 1]
        if stamp is not None:
            msg.header.stamp = stamp
        msg.tick, msg.id, msg.leader = int(view.tick), robot, leader[k]
        msg.odometry.linear.x, msg.odometry.linear.y = velocity[k]
        msg.odometry.angular.z = omega[k]
        msg.leader_command.x, msg.leader_command.y = leader_command[k]
        for name, values in links.items():
            setattr(msg, name, packed(values[a:b], values.dtype))
        out = msg.heard
        out.leaders = view.own.leaders
        out.id = msg.neighbour_ids
        for name, values in heard.items():
            setattr(out, name, packed(values[a:b], FIELD_DTYPES[name]))


def check_robot_command(msg: RobotCommand, leaders: int) -> None:
    """WireError unless the RobotCommand's broadcast has the rows of `leaders` leaders."""
    for name in ("leader_hops", "leader_velocity", "leader_direction", "help"):
        size = len(getattr(msg.broadcast, name))
        if size != _row_size(name, leaders):
            raise WireError(f"broadcast.{name}: {size} values for {leaders} leaders")


def robot_commands_to_msgs(
    tick: int,
    ids: np.ndarray,
    command: np.ndarray,
    b: Broadcast,
    msgs: list[RobotCommand],
    stamp: object = None,
) -> None:
    """Fill msgs[k] (reused from tick to tick) with the decision of robot ids[k] for `tick`:
    command[k] (m/s, body frame) and row k of `b`."""
    columns = {}
    for name in FIELD_DTYPES:
        value = getattr(b, name)
        shape = row_shape(name, b.leaders)
        columns[name] = value.tolist() if shape == () else value.reshape(len(b), -1)
    moves = command.tolist()
    for k, (robot, msg) in enumerate(zip(ids.tolist(), msgs, strict=True)):
        if stamp is not None:
            msg.header.stamp = stamp
        msg.tick, msg.id = int(tick), robot
        msg.cmd_vel.linear.x, msg.cmd_vel.linear.y = moves[k]
        out = msg.broadcast
        out.id = robot
        for name, column in columns.items():
            value = column[k]
            if isinstance(column, np.ndarray) and name not in ("velocity", "command"):
                value = packed(value, FIELD_DTYPES[name])
            setattr(out, name, value)


def robot_commands_from_msgs(
    msgs: list[RobotCommand], leaders: int
) -> tuple[np.ndarray, np.ndarray, Broadcast]:
    """(ids (n,), command (n, 2) m/s body frame, Broadcast) from RobotCommand messages that
    passed `check_robot_command`."""
    n = len(msgs)
    said = [m.broadcast for m in msgs]
    columns = {}
    for name, dtype in FIELD_DTYPES.items():
        shape = (n, *row_shape(name, leaders))
        if name in ("velocity", "command"):
            columns[name] = np.array([getattr(s, name) for s in said], dtype).reshape(shape)
        elif len(shape) == 1:
            columns[name] = np.array([getattr(s, name) for s in said], dtype)
        else:
            columns[name] = _joined((getattr(s, name) for s in said), dtype).reshape(shape)
    ids = np.array([m.id for m in msgs], np.int64)
    command = np.array([(m.cmd_vel.linear.x, m.cmd_vel.linear.y) for m in msgs]).reshape(n, 2)
    return ids, command, Broadcast(**columns)
