"""Locality by construction: the rules see only body-frame data; moving the world moves nothing."""

from __future__ import annotations

from dataclasses import fields

import numpy as np
import pytest
from views import build_view

from swarm_robot import controller
from swarm_robot.local_view import Broadcast
from swarm_robot.params import ControllerParams

PARAMS = ControllerParams.preset("stretch", warmup_ticks=0)
"""The strategy with every mechanism (the paper's All, and critical links and demand flow)."""
LEADERS = {0: 0, 1: 1, 2: 2}


def swarm(n: int = 60, seed: int = 4) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return rng.uniform(-2.5, 2.5, (n, 2)), rng.uniform(-np.pi, np.pi, n)


def run(
    positions: np.ndarray, headings: np.ndarray, ticks: int, broadcasts: Broadcast | None = None
):
    """A holonomic toy world: each robot moves by its command for 1/60 s, heading fixed."""
    broadcasts = broadcasts or Broadcast.initial(len(positions), len(LEADERS))
    history = []
    for _ in range(ticks):
        view = build_view(
            positions, headings, broadcasts=broadcasts, leaders=len(LEADERS), leader_ids=LEADERS
        )
        decision = controller.step(view, PARAMS)
        c, s = np.cos(headings), np.sin(headings)
        cmd = decision.command
        positions = (
            positions
            + np.column_stack((c * cmd[:, 0] - s * cmd[:, 1], s * cmd[:, 0] + c * cmd[:, 1])) / 60
        )
        broadcasts = decision.broadcast
        history.append(decision)
    return history, positions


def rotate(points: np.ndarray, angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return points @ np.array([[c, s], [-s, c]])


@pytest.mark.parametrize("angle", [0.3, 1.0, 2.5, -2.0])
def test_rotating_and_translating_the_world_changes_no_decision(angle):
    positions, headings = swarm()
    warm, positions = run(positions, headings, 30)
    state = warm[-1].broadcast
    (reference,), _ = run(positions, headings, 1, state.copy())
    moved = rotate(positions, angle) + np.array([13.0, -7.0])
    (turned,), _ = run(moved, headings + angle, 1, state.copy())
    np.testing.assert_allclose(turned.command, reference.command, atol=1e-9)
    for f in fields(Broadcast):
        np.testing.assert_allclose(
            getattr(turned.broadcast, f.name),
            getattr(reference.broadcast, f.name),
            atol=1e-9,
            err_msg=f.name,
        )


def test_quarter_turn_keeps_discrete_public_variables_for_hundreds_of_ticks():
    positions, headings = swarm()
    reference, _ = run(positions, headings, 300)
    turned, _ = run(rotate(positions, np.pi / 2), headings + np.pi / 2, 300)
    for a, b in zip(reference, turned, strict=True):
        for name in (
            "boundary",
            "large_boundary",
            "leader_hops",
            "boundary_hops",
            "thickness",
            "centre_hops",
        ):
            np.testing.assert_array_equal(getattr(a.broadcast, name), getattr(b.broadcast, name))
