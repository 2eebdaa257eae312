"""Conversion between the numpy types of the rules and the swarm_msgs messages.

One place knows the wire layout: per-robot rows flattened row-major, with the row width of
each Broadcast field (1, 2, L or 2L); the batch messages (LocalViewBatch, CommandBatch) and
the per-robot ones (LocalView, RobotCommand) share those broadcast columns. Views, commands
and ground truth are written and read serialized (swarm_robot.cdr: nodes subscribe with
`raw=True` and publish bytes, no rclpy message objects on the way). Malformed messages raise
`WireError` (not CDR, wrong lengths, indices out of range, or another leader count than the
receiver's); callers drop them (swarm_robot.drops).
"""

from __future__ import annotations

import array
import math
from collections.abc import Callable
from dataclasses import fields
from typing import Protocol

import numpy as np
from builtin_interfaces.msg import Time

from swarm_msgs.msg import (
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


def _row_size(name: str, leaders: int) -> int:
    return math.prod(row_shape(name, leaders))


def _stamp(stamp: Time | None) -> dict[str, int]:
    if stamp is None:
        return {}
    return {"header.stamp.sec": stamp.sec, "header.stamp.nanosec": stamp.nanosec}


def _check_leaders(sent: int, leaders: int) -> None:
    """WireError unless a message made for `sent` leaders meets a receiver of `leaders`."""
    if sent != leaders:
        raise WireError(f"{sent} leaders, expected {leaders} (another leaders setting?)")


def _broadcast_fields(prefix: str, ids: np.ndarray, b: Broadcast) -> dict[str, object]:
    """The fields (under `prefix`) of a BroadcastBatch of robots `ids`, one row of `b` each,
    flattened row-major (per-robot messages use the same paths, one message per row)."""
    fields = {f"{prefix}leaders": b.leaders, f"{prefix}id": ids}
    fields.update({f"{prefix}{name}": getattr(b, name) for name in FIELD_DTYPES})
    return fields


def _broadcast_rows(f: dict[str, np.ndarray], prefix: str, rows: int, leaders: int) -> Broadcast:
    """`rows` broadcasts from decoded fields (under `prefix`) whose sizes were checked."""
    return Broadcast(
        **{
            name: f[prefix + name]
            .reshape(rows, *row_shape(name, leaders))
            .astype(dtype, copy=False)
            for name, dtype in FIELD_DTYPES.items()
        }
    )


def _decoded(msg_type: type, raw: bytes) -> dict[str, np.ndarray]:
    """The fields of one serialized message; WireError if it is not one."""
    fields = cdr.decode_one(msg_type, raw)
    if fields is None:
        raise WireError("truncated or not CDR")
    return fields


def _sized(f: dict[str, np.ndarray], expected: dict[str, int]) -> None:
    """WireError unless each sequence field f[name] of one message holds expected[name] values."""
    for name, count in expected.items():
        if f[name].size != count:
            raise WireError(f"{name}: {f[name].size} values, expected {count}")


def _broadcast_batch(
    f: dict[str, np.ndarray], prefix: str, leaders: int
) -> tuple[np.ndarray, Broadcast]:
    """(ids (n,), Broadcast) of the BroadcastBatch under `prefix` of one decoded message;
    WireError if an array is off or it was made for another leader count."""
    _check_leaders(int(f[prefix + "leaders"][0]), leaders)
    ids = f[prefix + "id"].astype(np.int64)
    n = ids.size
    _sized(f, {prefix + name: n * _row_size(name, leaders) for name in FIELD_DTYPES})
    return ids, _broadcast_rows(f, prefix, n, leaders)


def _peek(msg_type: type, raw: bytes, paths: tuple[str, ...]) -> tuple:
    try:
        return cdr.peek(msg_type, raw, paths)
    except ValueError as error:
        raise WireError(f"{msg_type.__name__}: {error}") from error


def view_tick(raw: bytes) -> int:
    """The tick of a serialized LocalView; WireError if it is not one."""
    return int(_peek(LocalViewMsg, raw, ("tick",))[0])


def views_header(raw: bytes) -> tuple[int, Time]:
    """(tick, stamp) of a serialized LocalViewBatch; WireError if it is not one."""
    tick, sec, nanosec = _peek(
        LocalViewBatch, raw, ("tick", "header.stamp.sec", "header.stamp.nanosec")
    )
    return int(tick), Time(sec=sec, nanosec=nanosec)


def views_to_raw(
    ids: np.ndarray,
    view: LocalView,
    heard_ids: np.ndarray,
    heard_row: np.ndarray,
    heard: Broadcast,
    stamp: Time | None = None,
) -> bytes:
    """The serialized LocalViewBatch of robots `ids`: `heard` holds each distinct neighbour's
    broadcast once, `heard_row` (E,) names the row each link hears (`view.heard` is unused)."""
    fields = {
        **_stamp(stamp),
        "tick": view.tick,
        "ids": ids,
        "velocity": view.velocity,
        "omega": view.omega,
        "leader": view.leader,
        "leader_command": view.leader_command,
        "edge_robot": view.edge_robot,
        "neighbour_ids": view.neighbour_id,
        "rel_x": view.rel_pos[:, 0],
        "rel_y": view.rel_pos[:, 1],
        "rel_heading": view.rel_heading,
        "heard_row": heard_row,
        **_broadcast_fields("heard.", heard_ids, heard),
    }
    return cdr.encode_one(LocalViewBatch, fields)


def views_from_raw(
    raw: bytes, own: Callable[[np.ndarray], Broadcast]
) -> tuple[np.ndarray, LocalView]:
    """(ids (B,), LocalView) of a serialized LocalViewBatch; `own(ids)` gives the robots' own
    last broadcasts. WireError if it is malformed or made for another leader count."""
    f = _decoded(LocalViewBatch, raw)
    ids = f["ids"].astype(np.int64)
    b, e = ids.size, f["neighbour_ids"].size
    if b == 0:
        raise WireError("no robots")
    mine = own(ids)
    _, heard = _broadcast_batch(f, "heard.", mine.leaders)
    per_link = ("edge_robot", "rel_x", "rel_y", "rel_heading", "heard_row")
    _sized(f, {"velocity": 2 * b, "omega": b, "leader": b, "leader_command": 2 * b})
    _sized(f, dict.fromkeys(per_link, e))
    heard_row = f["heard_row"].astype(np.int64)
    edge_robot = f["edge_robot"].astype(np.int64)
    if e and (
        heard_row.max() >= len(heard) or edge_robot.max() >= b or np.any(np.diff(edge_robot) < 0)
    ):
        raise WireError("edge_robot or heard_row out of range or not ascending")
    view = LocalView(
        velocity=f["velocity"].reshape(b, 2),
        omega=f["omega"],
        leader=f["leader"].astype(np.int64),
        leader_command=f["leader_command"].reshape(b, 2),
        own=mine,
        edge_robot=edge_robot,
        neighbour_id=f["neighbour_ids"].astype(np.int64),
        rel_pos=np.column_stack((f["rel_x"], f["rel_y"])),
        rel_heading=f["rel_heading"],
        heard=Heard(heard, heard_row),
        tick=int(f["tick"][0]),
    )
    return ids, view


def commands_to_raw(
    tick: int, ids: np.ndarray, command: np.ndarray, b: Broadcast, stamp: Time | None = None
) -> bytes:
    """The serialized CommandBatch of robots `ids` for `tick`: command (n, 2) m/s body frame,
    and their new broadcasts `b`."""
    fields = {**_stamp(stamp), "tick": tick, "ids": ids, "cmd_vel": command}
    return cdr.encode_one(CommandBatch, {**fields, **_broadcast_fields("broadcast.", ids, b)})


def commands_from_fields(
    f: dict[str, np.ndarray], leaders: int
) -> tuple[np.ndarray, np.ndarray, Broadcast]:
    """(ids (n,), command (n, 2) m/s body frame, Broadcast) of a CommandBatch's fields
    (`command_fields`); WireError if an array is off or it was made for another leader count."""
    ids = f["ids"].astype(np.int64)
    sent, b = _broadcast_batch(f, "broadcast.", leaders)
    _sized(f, {"cmd_vel": 2 * ids.size})
    if not np.array_equal(sent, ids):
        raise WireError("broadcast ids differ from command ids")
    return ids, f["cmd_vel"].reshape(-1, 2), b


def command_fields(raw: bytes) -> dict[str, np.ndarray]:
    """The fields of a serialized CommandBatch (its tick and claimed ids to look at before
    `commands_from_fields`); WireError if it is not one."""
    return _decoded(CommandBatch, raw)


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
        **_broadcast_fields("heard.", view.neighbour_id, view.heard),
    }
    lengths = {name: links for name in ("neighbour_ids", "rel_x", "rel_y", "rel_heading")}
    lengths["heard.id"] = links
    for name in FIELD_DTYPES:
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
        heard=_broadcast_rows(f, "heard.", e, own.leaders),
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
        **_broadcast_fields("broadcast.", ids, b),
    }
    lengths = {f"broadcast.{name}": np.full(n, _row_size(name, b.leaders)) for name in SEQUENCES}
    return cdr.encode(RobotCommand, n, fields, lengths)


def command_sender(raw: bytes) -> tuple[int, int]:
    """(tick, robot id) of a serialized RobotCommand; WireError if it is not one."""
    tick, robot = _peek(RobotCommand, raw, ("tick", "id"))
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
    command = np.column_stack((f["cmd_vel.linear.x"], f["cmd_vel.linear.y"]))
    return f["id"].astype(np.int64), command, _broadcast_rows(f, "broadcast.", n, leaders), errors


def warm_up(leaders: int) -> None:
    """Encode and decode two made-up robots' views and commands (batch and per robot), so
    that the codec's kernels are compiled or loaded from numba's cache now and not at the
    first tick."""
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
    views_from_raw(views_to_raw(ids, view, ids, pair, own), lambda _: own)
    commands_from_fields(command_fields(commands_to_raw(0, ids, np.zeros((2, 2)), own)), leaders)


class Truth(Protocol):
    """World-frame state of the m live robots of a tick (swarm_world.world.GroundTruth)."""

    tick: int
    time: float
    ids: np.ndarray
    positions: np.ndarray
    headings: np.ndarray
    velocities: np.ndarray
    leader_ids: np.ndarray


def truth_to_raw(
    truth: Truth, boundary: np.ndarray, stamp: Time, run: str, robots: int, ranges: tuple
) -> bytes:
    """The serialized GroundTruth of `truth` (stamp `stamp`) with each live robot's boundary
    flag (m,), the run's token, its initial number of robots and (radio range, robot radius)."""
    fields = {
        **_stamp(stamp),
        "run": run,
        "robots": robots,
        "radio_range": ranges[0],
        "robot_radius": ranges[1],
        "tick": truth.tick,
        "time": truth.time,
        "ids": truth.ids,
        "x": truth.positions[:, 0],
        "y": truth.positions[:, 1],
        "theta": truth.headings,
        "vx": truth.velocities[:, 0],
        "vy": truth.velocities[:, 1],
        "leader_ids": truth.leader_ids,
        "boundary": boundary,
    }
    return cdr.encode_one(GroundTruth, fields)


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
