"""ROS 2 parameters declared from a dataclass of typed defaults, validated once by it."""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import Any

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node

SCALARS = (bool, int, float, str)


def declare_dataclass(node: Node, defaults: Any, skip: Iterable[str] = ()) -> dict[str, Any]:
    """Declare one parameter per scalar field of the dataclass instance `defaults` (its value
    is the default) and return the values set, for the dataclass to validate."""
    values = {}
    for f in dataclasses.fields(defaults):
        default = getattr(defaults, f.name)
        if f.name in skip or not isinstance(default, SCALARS):
            continue
        descriptor = ParameterDescriptor(
            description=f"{type(defaults).__name__}.{f.name}", dynamic_typing=True
        )
        value = node.declare_parameter(f.name, default, descriptor).value
        values[f.name] = (
            float(value) if isinstance(default, float) and isinstance(value, int) else value
        )
    return values
