"""Shared fixtures.

Each pytest process gets its own ROS 2 domain, chosen before any test initialises rclpy, so
test runs (and pytest-xdist workers) on this host do not hear each other. Subprocesses that
a test starts inherit it through the environment.
"""

import os
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def _pick_domain_id() -> int:
    """A domain id in 10..99, distinct per test process."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "")  # 'gw0', 'gw1', ... under xdist
    if worker.startswith("gw") and worker[2:].isdigit():
        # Workers of one run share the parent (the xdist controller) and differ by index.
        return 10 + (os.getppid() * 7 + int(worker[2:])) % 90
    return 10 + os.getpid() % 90


ROS_DOMAIN_ID = _pick_domain_id()
os.environ["ROS_DOMAIN_ID"] = str(ROS_DOMAIN_ID)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture(scope="session")
def ros_domain_id() -> int:
    return ROS_DOMAIN_ID


@pytest.fixture
def rclpy_context():
    """An initialised rclpy Context of its own (this process's domain), shut down after."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=ROS_DOMAIN_ID)
    try:
        yield context
    finally:
        context.try_shutdown()
