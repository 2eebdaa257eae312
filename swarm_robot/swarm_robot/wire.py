"""Conversion between the numpy types of the rules and the swarm_msgs messages.

One place knows the wire layout: per-robot rows flattened row-major, with the row width of
each Broadcast field (1, 2, L or 2L). Robot nodes, world nodes and the recorder all convert
here. Malformed messages raise `WireError` (wrong lengths, indices out of range, or another
leader count than the receiver's); callers drop them (swarm_robot.drops).
"""

from __future__ import annotations

import array
from dataclasses import fields

import numpy as np

from swarm_msgs.msg import (
    Broadcast as BroadcastMsg,
)
from swarm_msgs.msg import (
    BroadcastBatch,
    CommandBatch,
    GroundTruth,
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


def check_leaders(sent: int, leaders: int) -> None:
    """WireError unless a message made for `sent` leaders meets a receiver of `leaders`."""
    if sent != leaders:
        raise WireError(f"{sent} leaders, expected {leaders} (another leaders setting?)")


def broadcast_from_msg(msg: BroadcastBatch, leaders: int) -> tuple[np.ndarray, Broadcast]:
    """(ids (n,), Broadcast) from a BroadcastBatch for `leaders` leaders; WireError if an
    array is off or the message has another leader count."""
    check_leaders(int(msg.leaders), leaders)
    ids = np.asarray(msg.id, dtype=np.int64)
    n = ids.size
    columns = {}
    for name, dtype in FIELD_DTYPES.items():
        shape = (n, *row_shape(name, leaders))
        columns[name] = unpacked(getattr(msg, name), dtype, int(np.prod(shape)), name).reshape(
            shape
        )
    return ids, Broadcast(**columns)


def broadcast_to_single(robot_id: int, b: Broadcast) -> BroadcastMsg:
    """One robot's broadcast (a 1-row Broadcast) as a Broadcast message."""
    msg = BroadcastMsg()
    msg.id = int(robot_id)
    for name, dtype in FIELD_DTYPES.items():
        value = getattr(b, name)[0]
        if row_shape(name, b.leaders) == ():
            setattr(msg, name, value.item())
        else:
            setattr(msg, name, packed(value, dtype))
    return msg


def broadcast_from_single(msg: BroadcastMsg, leaders: int) -> Broadcast:
    """A Broadcast message as a 1-row Broadcast; WireError if an array is off or it was made
    for another leader count."""
    check_leaders(len(msg.leader_hops), leaders)
    columns = {}
    for name, dtype in FIELD_DTYPES.items():
        shape = (1, *row_shape(name, leaders))
        value = getattr(msg, name)
        if shape == (1,):
            columns[name] = np.array([value], dtype=dtype)
        else:
            columns[name] = unpacked(value, dtype, int(np.prod(shape)), name).reshape(shape)
    return Broadcast(**columns)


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
    if b == 0:
        raise WireError("no robots")
    e = len(msg.neighbour_ids)
    _, heard = broadcast_from_msg(msg.heard, own.leaders)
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


def single_view_to_msg(robot_id: int, view: LocalView, stamp: object = None) -> LocalViewMsg:
    """A 1-robot view (all links heard by robot 0) as a LocalView message."""
    msg = LocalViewMsg()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.tick = int(view.tick)
    msg.id = int(robot_id)
    msg.odometry.linear.x, msg.odometry.linear.y = (float(v) for v in view.velocity[0])
    msg.odometry.angular.z = float(view.omega[0])
    msg.leader = int(view.leader[0])
    msg.leader_command.x, msg.leader_command.y = (float(v) for v in view.leader_command[0])
    msg.neighbour_ids = packed(view.neighbour_id, np.uint32)
    msg.rel_x = packed(view.rel_pos[:, 0], np.float64)
    msg.rel_y = packed(view.rel_pos[:, 1], np.float64)
    msg.rel_heading = packed(view.rel_heading, np.float64)
    broadcast_to_msg(view.neighbour_id, view.heard, msg.heard)
    return msg


def single_view_from_msg(msg: LocalViewMsg, own: Broadcast) -> LocalView:
    """A LocalView message as a 1-robot LocalView."""
    e = len(msg.neighbour_ids)
    _, heard = broadcast_from_msg(msg.heard, own.leaders)
    if len(heard) != e:
        raise WireError(f"heard: {len(heard)} rows for {e} neighbours")
    return LocalView(
        velocity=np.array([[msg.odometry.linear.x, msg.odometry.linear.y]]),
        omega=np.array([msg.odometry.angular.z]),
        leader=np.array([msg.leader]),
        leader_command=np.array([[msg.leader_command.x, msg.leader_command.y]]),
        own=own,
        edge_robot=np.zeros(e, np.int64),
        neighbour_id=np.asarray(msg.neighbour_ids, dtype=np.int64),
        rel_pos=np.column_stack(
            (
                unpacked(msg.rel_x, np.float64, e, "rel_x"),
                unpacked(msg.rel_y, np.float64, e, "rel_y"),
            )
        ),
        rel_heading=unpacked(msg.rel_heading, np.float64, e, "rel_heading"),
        heard=heard,
        tick=int(msg.tick),
    )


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


def commands_from_msg(msg: CommandBatch, leaders: int) -> tuple[np.ndarray, np.ndarray, Broadcast]:
    """(ids (n,), command (n, 2) m/s body frame, Broadcast) from a CommandBatch."""
    ids = np.asarray(msg.ids, dtype=np.int64)
    command = unpacked(msg.cmd_vel, np.float64, 2 * ids.size, "cmd_vel").reshape(-1, 2)
    sent, b = broadcast_from_msg(msg.broadcast, leaders)
    if not np.array_equal(sent, ids):
        raise WireError("broadcast ids differ from command ids")
    return ids, command, b


def single_command_to_msg(
    tick: int, robot_id: int, command: np.ndarray, b: Broadcast, stamp: object = None
) -> RobotCommand:
    """One robot's decision (command (1, 2), 1-row Broadcast) as a RobotCommand."""
    msg = RobotCommand()
    if stamp is not None:
        msg.header.stamp = stamp
    msg.tick = int(tick)
    msg.id = int(robot_id)
    msg.cmd_vel.linear.x, msg.cmd_vel.linear.y = (float(v) for v in command[0])
    msg.broadcast = broadcast_to_single(robot_id, b)
    return msg


def single_command_from_msg(msg: RobotCommand, leaders: int) -> tuple[int, np.ndarray, Broadcast]:
    """(id, command (1, 2), 1-row Broadcast) from a RobotCommand."""
    command = np.array([[msg.cmd_vel.linear.x, msg.cmd_vel.linear.y]])
    return int(msg.id), command, broadcast_from_single(msg.broadcast, leaders)


def truth_from_msg(msg: GroundTruth) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ids (m,), positions (m, 2) m, leader ids (L,)) of a GroundTruth; WireError unless the
    ids ascend within 0..robots-1, every position is finite and every leader is among them."""
    ids = np.asarray(msg.ids, dtype=np.int64)
    m = ids.size
    positions = np.column_stack(
        (unpacked(msg.x, np.float64, m, "x"), unpacked(msg.y, np.float64, m, "y"))
    )
    leaders = np.asarray(msg.leader_ids, dtype=np.int64)
    if m and (ids[-1] >= msg.robots or np.any(np.diff(ids) <= 0)):
        raise WireError(f"ids not ascending within 0..{msg.robots - 1}")
    if not np.isfinite(positions).all():
        raise WireError("non-finite positions")
    if not np.isin(leaders, ids).all():
        raise WireError("leader ids not among the live robots")
    return ids, positions, leaders
