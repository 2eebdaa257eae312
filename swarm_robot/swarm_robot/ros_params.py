"""ROS 2 parameters from a configuration schema (swarm_robot.schema): the ROS adapter.

Each key becomes a statically typed parameter whose descriptor carries the key's meaning,
unit, allowed values (``additional_constraints``, and the numeric range) and ``read_only``
for every key that cannot change during a run, so ``ros2 param set`` of such a key is
refused with a reason. Keys that may change (``Limit.runtime``) are checked by the schema in
an on-set callback, which refuses a bad value with the schema's message; the node applies
accepted values in its post-set callback. Overrides (``-p``, ``--params-file``) go through
the same checks at declaration; an integer is taken for a float key. A mapping key (e.g.
``leader_params``) is a string parameter holding YAML, such as ``"{angles: [0, 3.14]}"``.

A node process starts with `start_node` and spins its nodes inside `spinning`, which ends
quietly on Ctrl-C or SIGTERM and always shuts rclpy down.
"""

from __future__ import annotations

import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping
from contextlib import contextmanager
from typing import Any, TypeVar

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation
from rclpy.node import Node
from rclpy.parameter import Parameter

from swarm_robot.schema import ConfigError, Key, Schema, dump_yaml, load_yaml_text

_ROS_TYPES = {
    bool: ParameterType.PARAMETER_BOOL,
    int: ParameterType.PARAMETER_INTEGER,
    float: ParameterType.PARAMETER_DOUBLE,
    str: ParameterType.PARAMETER_STRING,
    dict: ParameterType.PARAMETER_STRING,
    list: ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor(key: Key) -> ParameterDescriptor:
    """The key's descriptor: type, meaning and unit, allowed values, read-only or not."""
    lim = key.limit
    unit = f" [{lim.unit}]" if lim.unit else ""
    d = ParameterDescriptor(
        name=key.name,
        type=_ROS_TYPES[key.kind],
        description=f"{lim.doc or key.name}{unit}",
        additional_constraints=key.allowed()
        + ("; YAML text" if key.kind is dict else "")
        + ("" if lim.runtime else "; fixed for the run (read-only)"),
        read_only=not lim.runtime,
    )
    low, high = key.bounds()
    if key.kind is int and (lim.low is not None or lim.high is not None):
        d.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
    elif key.kind is float and (lim.low is not None or lim.high is not None):
        d.floating_point_range = [FloatingPointRange(from_value=low, to_value=high, step=0.0)]
    return d


def to_ros(key: Key, value: Any) -> Any:
    """The parameter value of a key's value (a mapping becomes YAML text)."""
    return dump_yaml(dict(value), flow=True).strip() if key.kind is dict else value


def from_ros(key: Key, value: Any) -> Any:
    """A key's checked value from a parameter value (YAML text for a mapping)."""
    if key.kind is dict and isinstance(value, str):
        value = load_yaml_text(value, key.name) if value.strip() else {}
        value = {} if value is None else value
    if key.kind is list and isinstance(value, tuple | list):
        value = list(value)
    return key.check(value)


def declare(
    node: Node,
    schema: Schema,
    defaults: Mapping[str, Any] | None = None,
    names: Iterable[str] | None = None,
) -> dict[str, Any]:
    """Declare the parameters `names` (default: all keys) of `schema`, with the values of
    `defaults` (default: the dataclass defaults) unless overridden; returns the checked
    values. ConfigError for an override the schema refuses."""
    values = {}
    for name in schema.keys if names is None else names:
        key = schema.keys[name]
        value = (defaults or {}).get(name, key.default)
        given = _override(node, name)
        if given is not None:
            value = from_ros(key, given)
        node.declare_parameter(name, to_ros(key, value), descriptor(key), ignore_override=True)
        values[name] = value
    return values


def _override(node: Node, name: str) -> Any:
    """The value given for `name` by -p or --params-file, or None. (rclpy keeps overrides
    in Node._parameter_overrides and has no public accessor; reading them ourselves lets the
    schema, not rclpy's type check, judge them.)"""
    given = node._parameter_overrides.get(name)
    return None if given is None or given.type_ == Parameter.Type.NOT_SET else given.value


def watch(
    node: Node, schema: Schema, current: Callable[[], Any], apply: Callable[[Any], None]
) -> None:
    """Validate changes of `schema`'s runtime keys on `node` against the instance
    `current()`; `apply` gets the new instance once they are set."""
    pending: list[Any] = []

    def on_set(params: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in schema}
        try:
            checked = {n: from_ros(schema.keys[n], v) for n, v in changes.items()}
            pending[:] = [schema.build(checked, base=current())] if changes else []
        except ConfigError as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def post_set(_params: list[Parameter]) -> None:
        if pending:
            apply(pending.pop())

    node.add_on_set_parameters_callback(on_set)
    node.add_post_set_parameters_callback(post_set)


N = TypeVar("N", bound=Node)


def start_node(prog: str, argv: list[str] | None, make: Callable[[], N]) -> N | None:
    """rclpy.init(argv) and the node `make()`; on bad ROS arguments or bad configuration one
    line on stderr, rclpy shut down, and None (the caller exits 2)."""
    error = _init_quietly(argv)
    if error:
        print(f"{prog}: bad ROS arguments: {error}", file=sys.stderr)
        return None
    try:
        return make()
    except ConfigError as error:
        print(f"{prog}: {error}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


def interrupted(error: BaseException | None) -> bool:
    """Whether `error` comes of Ctrl-C or SIGTERM: a KeyboardInterrupt, or an error it caused
    or was raised while it was handled, such as the SystemError a compiled kernel raises when
    the KeyboardInterrupt hits the Python it calls back into (numba unpickles a constant for
    every array a cached kernel returns)."""
    while error is not None:
        if isinstance(error, KeyboardInterrupt):
            return True
        error = error.__cause__ or error.__context__
    return False


@contextmanager
def spinning(*nodes: Node, executor: Executor | None = None) -> Iterator[Executor]:
    """An executor of `nodes` (a SingleThreadedExecutor unless given) for the with-block.
    Ctrl-C and SIGTERM (KeyboardInterrupt, ExternalShutdownException) end the block quietly;
    so do the RuntimeError that rclpy's EventsExecutor raises instead when the
    KeyboardInterrupt hits one of its callbacks and the SystemError of a Ctrl-C inside a
    compiled kernel: errors raised once rclpy's signal handler has shut the context down, or
    `interrupted`. However it ends, the executor and the nodes are destroyed and rclpy is shut
    down."""
    executor = executor or SingleThreadedExecutor()
    for node in nodes:
        executor.add_node(node)
    try:
        yield executor
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (RuntimeError, SystemError) as error:
        if rclpy.ok() and not interrupted(error):
            raise
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
        rclpy.try_shutdown()


def _init_quietly(argv: list[str] | None) -> str:
    """rclpy.init(argv); rcl's own error lines are dropped, its error returned in one line
    ('' on success, when anything rcl printed is passed on)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as captured:
        os.dup2(captured.fileno(), 2)
        try:
            rclpy.init(args=argv)
        except rclpy_implementation.RCLError as error:
            return _rcl_message(error)
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        captured.seek(0)
        sys.stderr.write(captured.read().decode(errors="replace"))
    return ""


def _rcl_message(error: Exception) -> str:
    """rcl's error without its source locations (', at /path/file.c:123')."""
    text = str(error).removeprefix("failed to initialize rcl: ")
    return " ".join(part for part in text.split(", at ") if not part.startswith("/")).strip()
