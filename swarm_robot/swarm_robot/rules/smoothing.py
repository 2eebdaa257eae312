"""Command smoothing: a low-pass filter on the chosen motion vector, against sensing noise.

Noisy relative positions make the flocking and boundary-tension forces jitter from tick to
tick. A differential-drive robot drives only when its heading is within `drive_angle` of the
desired direction, so a robot whose forces nearly cancel turns in place after a jittering
direction instead of moving. With smoothing s the command is

    c_k = s R(-omega / tick_rate) c_{k-1} + (1 - s) u_k,

where u_k is this tick's unsmoothed command, c_{k-1} the command broadcast last tick (the
robot's own memory) and R(-omega / tick_rate) turns it into this tick's body frame (omega
from odometry). Zero-mean noise in u_k shrinks by sqrt((1 - s) / (1 + s)); s = 0 is off.
"""

from __future__ import annotations

import math

from swarm_robot.rules.neighbourhood import kernel


@kernel
def smoothed(
    cx: float, cy: float, last_x: float, last_y: float, turn: float, share: float
) -> tuple[float, float]:
    """The command (cx, cy) m/s blended with the last one, turned by -turn (rad, this tick's
    own turn omega / tick_rate) into this tick's frame:
    share * R(-turn) last + (1 - share) * command."""
    c, s = math.cos(-turn), math.sin(-turn)
    return (
        share * (c * last_x - s * last_y) + (1.0 - share) * cx,
        share * (s * last_x + c * last_y) + (1.0 - share) * cy,
    )
