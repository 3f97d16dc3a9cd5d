"""Fixtures of the ROS 2 integration tests.

Rules every test follows (see tests/README.md):
- DDS stays on the loopback: ROS_AUTOMATIC_DISCOVERY_RANGE must be LOCALHOST here, and it
  is passed to every subprocess;
- every test has its own ROS_DOMAIN_ID in 100-230 (the other engineer uses < 100), from
  this process's pid and a counter, and held with a lock file for the test's duration so
  that two suites running at once do not share a domain;
- rclpy runs on a Context of its own per test, shut down at teardown;
- every process a test starts is killed by its own pid at teardown, also on failure, and
  the teardown fails if one survives.
"""

from __future__ import annotations

import fcntl
import itertools
import os
import shutil
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from helpers.procs import BIN_DIR, LAUNCHER, NODES, Launch  # noqa: E402

DOMAIN_MIN, DOMAIN_MAX = 100, 230
_SPAN = DOMAIN_MAX - DOMAIN_MIN + 1
_BASE = (os.getpid() * 2654435761) % _SPAN
_counter = itertools.count()
_used_domains: set[int] = set()
LOCK_DIR = Path("/tmp/dbw-integration-test-domains")


def _check_discovery_range() -> None:
    value = os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE")
    if value != "LOCALHOST":
        raise pytest.UsageError(
            f"ROS_AUTOMATIC_DISCOVERY_RANGE is {value!r}: these tests run only with "
            "ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (source scripts/ros-env.sh); no DDS "
            "traffic may leave the loopback"
        )


def pytest_configure(config):
    _check_discovery_range()


def pytest_sessionstart(session):
    missing = [b for b in (*NODES, "damp-by-wire") if not os.access(BIN_DIR / b, os.X_OK)]
    if missing:
        raise pytest.UsageError(
            f"missing binaries in {BIN_DIR}: {missing}; build first: cargo build --workspace"
        )
    if shutil.which("bash") is None or not os.access(LAUNCHER, os.X_OK):
        raise pytest.UsageError(f"{LAUNCHER} is not executable")


@pytest.fixture
def domain():
    """A ROS_DOMAIN_ID for this test alone (unique in the run; locked against other runs)."""
    _check_discovery_range()
    LOCK_DIR.mkdir(exist_ok=True)
    for _ in range(_SPAN):
        d = DOMAIN_MIN + (_BASE + next(_counter)) % _SPAN
        if d in _used_domains:
            continue
        f = open(LOCK_DIR / f"{d}.lock", "w")
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            f.close()
            continue
        _used_domains.add(d)
        try:
            yield d
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)
            f.close()
        return
    raise RuntimeError("no free ROS_DOMAIN_ID in 100-230")


@pytest.fixture
def ros_env(domain):
    """The environment of every subprocess of this test."""
    _check_discovery_range()
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    return env


@pytest.fixture
def ros(domain):
    """rclpy on its own Context on this test's domain."""
    from helpers.rosprobe import Ros

    r = Ros(domain)
    try:
        yield r
    finally:
        r.close()


@pytest.fixture
def launch(domain, ros_env, tmp_path):
    """`launch(args, name="run")` starts launch-scripts/sim.sh with `args` on this test's
    domain and a fresh run dir under tmp_path; teardown kills everything it started."""
    runs: list[Launch] = []

    def start(args, name="run"):
        run = Launch(args, tmp_path / name, domain, ros_env)
        runs.append(run)
        return run

    try:
        yield start
    finally:
        left = []
        for run in runs:
            left += run.stop()
        assert not left, f"processes still alive after teardown: {left}"
