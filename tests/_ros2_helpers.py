"""Helpers of the ROS 2 tests: a private ROS domain per test, localhost-only discovery, and the skip
where ROS 2's Python packages are not installed."""

from __future__ import annotations

import itertools
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
_DOMAINS = itertools.count()


def needs_rclpy() -> None:
    """Skip the test, with the reason, where rclpy (the [ros2] extra) does not import."""
    try:
        import rclpy  # noqa: F401
        from geometry_msgs.msg import WrenchStamped  # noqa: F401
    except ImportError as exc:
        pytest.skip(f"ROS 2 (rclpy) is not installed: pip install 'insertkit[ros2]' ({str(exc).splitlines()[0]})")


def ros_domain() -> int:
    """A ROS domain id in 120-219 for the next ROS 2 test of this process. Under pytest-xdist each worker
    draws from a block of its own (gw0 120-169, gw1 170-219 with two workers), so two workers of one run
    never share a domain; inside a block the pid offsets the start, so concurrent runs rarely cross-talk,
    and the counter gives each test of a worker a new domain."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    worker = int(os.environ.get("PYTEST_XDIST_WORKER", "gw0").removeprefix("gw"))
    block = 100 // max(1, workers)
    if block == 0 or worker >= workers:
        raise RuntimeError(f"more pytest-xdist workers ({workers}) than the 100 ROS domains 120-219 can give a block each")
    return 120 + worker * block + (os.getpid() * 7 + next(_DOMAINS)) % block


def ros_env() -> dict[str, str]:
    """The environment of a ROS 2 subprocess: a ROS_DOMAIN_ID of its own (:func:`ros_domain`), discovery
    on localhost only, this worktree's source."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(ros_domain())
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["PYTHONPATH"] = os.pathsep.join([str(SRC), env.get("PYTHONPATH", "")])
    return env


def start_sim(config: Path, env: dict[str, str], *extra: str) -> subprocess.Popen[str]:
    """``insertkit ros2-sim --config config`` in the background (killed by the caller); waits for its banner."""
    sim = subprocess.Popen([sys.executable, "-m", "insertkit", "ros2-sim", "--config", str(config), "--seconds", "600",
                            *extra], env=env, stderr=subprocess.PIPE, text=True)  # fmt: skip
    assert sim.stderr is not None
    t0 = time.monotonic()
    line = sim.stderr.readline()  # the banner: the node is up
    assert "serving" in line, line
    assert time.monotonic() - t0 < 120
    return sim


def stop_sim(sim: subprocess.Popen[str]) -> None:
    sim.terminate()
    try:
        sim.wait(timeout=30)
    except subprocess.TimeoutExpired:
        sim.kill()
