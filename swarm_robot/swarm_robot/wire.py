"""Conversion between the numpy types of the rules and the swarm_msgs messages.

One place knows the wire layout: per-robot rows flattened row-major, with the row width of
each Broadcast field (1, 2, L or 2L). Robot nodes, world nodes and the recorder all convert
here. Malformed messages raise `WireError` (wrong lengths, indices out of range, or another
leader count than the receiver's); callers drop them (swarm_robot.drops).
"""

from __future__ import annotations

import array
import math
from dataclasses import fields

import numpy as np
from builtin_interfaces.msg import Time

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
from swarm_robot import cdr
from swarm_robot.local_view import Broadcast, Heard, LocalView

TYPECODES = {"f": "d", "i": "i", "u": "I"}
"""array.array type code per numpy dtype kind (float64, int32, uint32)."""

FIELD_DTYPES = {f.name: getattr(Broadcast.initial(1, 1), f.name).dtype for f in fields(Broadcast)}
"""numpy dtype of each Broadcast field, as the rules make them."""


SEQUENCES = ("leader_hops", "leader_velocity", "leader_direction", "help")
"""The Broadcast fields that are sequences (L or 2L per robot) in a Broadcast message."""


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


def _row_size(name: str, leaders: int) -> int:
    return math.prod(row_shape(name, leaders))


def _stamp(stamp: Time | None) -> dict[str, int]:
    if stamp is None:
        return {}
    return {"header.stamp.sec": stamp.sec, "header.stamp.nanosec": stamp.nanosec}


def view_tick(raw: bytes) -> int:
    """The tick of a serialized LocalView; WireError if it is not one."""
    try:
        return int(cdr.peek(LocalViewMsg, raw, ("tick",))[0])
    except ValueError as error:
        raise WireError(f"LocalView: {error}") from error


def robot_views_to_raw(ids: np.ndarray, view: LocalView, stamp: Time | None = None) -> list[bytes]:
    """The serialized LocalView of robot ids[k], row k of `view` (links ascending by robot)."""
    leaders = view.own.leaders
    links = np.bincount(view.edge_robot, minlength=view.robots)
    fields = {
        **_stamp(stamp),
        "tick": view.tick,
        "id": ids,
        "odometry.linear.x": view.velocity[:, 0],
        "odometry.linear.y": view.velocity[:, 1],
        "odometry.angular.z": view.omega,
        "leader": view.leader,
        "leader_command.x": view.leader_command[:, 0],
        "leader_command.y": view.leader_command[:, 1],
        "neighbour_ids": view.neighbour_id,
        "rel_x": view.rel_pos[:, 0],
        "rel_y": view.rel_pos[:, 1],
        "rel_heading": view.rel_heading,
        "heard.leaders": leaders,
        "heard.id": view.neighbour_id,
    }
    lengths = {name: links for name in ("neighbour_ids", "rel_x", "rel_y", "rel_heading")}
    lengths["heard.id"] = links
    for name in FIELD_DTYPES:
        fields[f"heard.{name}"] = getattr(view.heard, name).ravel()
        lengths[f"heard.{name}"] = links * _row_size(name, leaders)
    return cdr.encode(LocalViewMsg, view.robots, fields, lengths)


def robot_views_from_raw(raws: list[bytes], leaders: int) -> tuple[cdr.Decoded, list[str]]:
    """Serialized LocalViews decoded, and for each one what is wrong with it ("" if nothing):
    not CDR, arrays that disagree with its neighbour count, broadcasts for other than
    `leaders` leaders."""
    d = cdr.decode(LocalViewMsg, raws)
    links = d.lengths["neighbour_ids"]
    errors = ["" if ok else "truncated or not CDR" for ok in d.ok.tolist()]
    checks = [("heard.leaders", d.fields["heard.leaders"], leaders)]
    checks += [(name, d.lengths[name], links) for name in ("rel_x", "rel_y", "rel_heading")]
    checks += [
        (f"heard.{name}", d.lengths[f"heard.{name}"], links * _row_size(name, leaders))
        for name in ("id", *FIELD_DTYPES)
    ]
    for name, got, expected in checks:
        expected = np.broadcast_to(expected, got.shape)
        for k in np.flatnonzero(got != expected).tolist():
            errors[k] = errors[k] or f"{name}: {got[k]}, expected {expected[k]}"
    return d, errors


def robot_views_batch(d: cdr.Decoded, own: Broadcast) -> LocalView:
    """Decoded LocalViews (all well-formed, one tick) as one batch, robot k's from message
    k; `own` are their last broadcasts."""
    f = d.fields
    links = d.lengths["neighbour_ids"]
    e = int(links.sum())
    heard = {
        name: f[f"heard.{name}"].reshape(e, *row_shape(name, own.leaders)).astype(dtype, copy=False)
        for name, dtype in FIELD_DTYPES.items()
    }
    return LocalView(
        velocity=np.column_stack((f["odometry.linear.x"], f["odometry.linear.y"])),
        omega=f["odometry.angular.z"],
        leader=f["leader"].astype(np.int64),
        leader_command=np.column_stack((f["leader_command.x"], f["leader_command.y"])),
        own=own,
        edge_robot=np.repeat(np.arange(links.size), links),
        neighbour_id=f["neighbour_ids"].astype(np.int64),
        rel_pos=np.column_stack((f["rel_x"], f["rel_y"])),
        rel_heading=f["rel_heading"],
        heard=Broadcast(**heard),
        tick=int(f["tick"][0]),
    )


def robot_commands_to_raw(
    tick: int, ids: np.ndarray, command: np.ndarray, b: Broadcast, stamp: Time | None = None
) -> list[bytes]:
    """The serialized RobotCommand of robot ids[k] for `tick`: command[k] (m/s, body frame)
    and row k of `b`."""
    n = len(ids)
    fields = {
        **_stamp(stamp),
        "tick": tick,
        "id": ids,
        "cmd_vel.linear.x": command[:, 0],
        "cmd_vel.linear.y": command[:, 1],
        "broadcast.id": ids,
    }
    lengths = {}
    for name in FIELD_DTYPES:
        value = getattr(b, name)
        fields[f"broadcast.{name}"] = value if value.ndim <= 1 else value.reshape(n, -1)
        if name in SEQUENCES:
            fields[f"broadcast.{name}"] = value.ravel()
            lengths[f"broadcast.{name}"] = np.full(n, _row_size(name, b.leaders))
    return cdr.encode(RobotCommand, n, fields, lengths)


def command_sender(raw: bytes) -> tuple[int, int]:
    """(tick, robot id) of a serialized RobotCommand; WireError if it is not one."""
    try:
        tick, robot = cdr.peek(RobotCommand, raw, ("tick", "id"))
    except ValueError as error:
        raise WireError(f"RobotCommand: {error}") from error
    return int(tick), int(robot)


def robot_commands_from_raw(
    raws: list[bytes], leaders: int
) -> tuple[np.ndarray, np.ndarray, Broadcast, list[str]]:
    """(ids (n,), command (n, 2) m/s body frame, Broadcast, errors) of serialized
    RobotCommands; errors[k] says what is wrong with message k ("" if nothing): its rows
    are meaningless then."""
    d = cdr.decode(RobotCommand, raws)
    f, n = d.fields, len(raws)
    errors = ["" if ok else "truncated or not CDR" for ok in d.ok.tolist()]
    for name in SEQUENCES:
        got = d.lengths[f"broadcast.{name}"]
        for k in np.flatnonzero(got != _row_size(name, leaders)).tolist():
            errors[k] = errors[k] or f"broadcast.{name}: {got[k]} values for {leaders} leaders"
    if any(errors):
        keep = [raw for raw, error in zip(raws, errors, strict=True) if not error]
        ids, command, said, _ = (
            robot_commands_from_raw(keep, leaders)
            if keep
            else (np.zeros(0, np.int64), np.zeros((0, 2)), Broadcast.initial(0, leaders), [])
        )
        return ids, command, said, errors
    said = {}
    for name, dtype in FIELD_DTYPES.items():
        said[name] = f[f"broadcast.{name}"].reshape(n, *row_shape(name, leaders)).astype(dtype)
    command = np.column_stack((f["cmd_vel.linear.x"], f["cmd_vel.linear.y"]))
    return f["id"].astype(np.int64), command, Broadcast(**said), errors


def warm_up(leaders: int) -> None:
    """Encode and decode two made-up robots' views and commands, so that the codec's kernels
    are compiled or loaded from numba's cache now and not at the first tick."""
    own = Broadcast.initial(2, leaders)
    pair = np.array([1, 0])
    view = LocalView(
        velocity=np.zeros((2, 2)),
        omega=np.zeros(2),
        leader=np.array([0, -1]),
        leader_command=np.zeros((2, 2)),
        own=own,
        edge_robot=np.array([0, 1]),
        neighbour_id=pair,
        rel_pos=np.zeros((2, 2)),
        rel_heading=np.zeros(2),
        heard=Heard(own, pair),
    )
    ids = np.arange(2)
    decoded, _ = robot_views_from_raw(robot_views_to_raw(ids, view), leaders)
    robot_views_batch(decoded, own)
    robot_commands_from_raw(robot_commands_to_raw(0, ids, np.zeros((2, 2)), own), leaders)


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
