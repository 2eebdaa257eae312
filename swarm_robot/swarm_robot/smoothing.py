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

import numpy as np

from swarm_robot.local_view import LocalView
from swarm_robot.neighbourhood import kernel
from swarm_robot.params import ControllerParams


def smoothed(view: LocalView, command: np.ndarray, p: ControllerParams) -> np.ndarray:
    """(B, 2) m/s, the commands `command` (B, 2) blended with each robot's last command."""
    if p.command_smoothing == 0.0:
        return command
    return smoothing_kernel(
        command, view.own.command, view.omega, float(p.tick_rate), p.command_smoothing
    )


@kernel
def smoothing_kernel(
    command: np.ndarray, last: np.ndarray, omega: np.ndarray, tick_rate: float, share: float
) -> np.ndarray:
    """(B, 2) share * R(-omega / tick_rate) last + (1 - share) * command."""
    out = np.empty(command.shape)
    for r in range(command.shape[0]):
        turn = -omega[r] / tick_rate
        c, s = math.cos(turn), math.sin(turn)
        out[r, 0] = share * (c * last[r, 0] - s * last[r, 1]) + (1.0 - share) * command[r, 0]
        out[r, 1] = share * (s * last[r, 0] + c * last[r, 1]) + (1.0 - share) * command[r, 1]
    return out
