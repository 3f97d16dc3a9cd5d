"""/clock: its type in the graph, and a stalled /clock reader.

/clock is best effort, keep last 1, volatile (runtime.rs clock_qos), as ROS's own clock
QoS: a "latest value" signal that nothing in the step protocol depends on sample by
sample, and that a stalled reader must not hold back."""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from helpers.procs import HANG_S, is_alive
from helpers.rosprobe import Recorder
from test_graph_names import discover

HELPERS = Path(__file__).resolve().parent / "helpers"


@pytest.mark.xfail(
    strict=True,
    reason="ros2-client 0.12.1's spinner subscribes /clock typed builtin_interfaces/msg/Time "
    "(its node.rs) in every node; rclpy and rclnodejs had the same bug and fixed it. "
    "strict: an upstream fix makes this XPASS and fails, so the marker gets removed.",
)
def test_clock_has_one_type(ros, launch):
    """/clock is rosgraph_msgs/msg/Clock and nothing else (README's graph table). A topic
    with two types is ambiguous to every ROS 2 tool (`ros2 topic echo` and rosbag2 need
    one type); the extra readers here are ros2-client's own sim-time subscriptions of
    each node, typed builtin_interfaces/msg/Time."""
    run = launch(["--duration-s", "40"])
    probe = ros.node("clock_probe")
    ros.start_spinning()
    discover(probe, "/", run)
    assert run.popen.poll() is None, "the launcher ended early:\n" + run.diagnostics()
    types = dict(probe.get_topic_names_and_types()).get("/clock")
    readers = sorted(
        (i.node_name, i.topic_type) for i in probe.get_subscriptions_info_by_topic("/clock")
    )
    assert types == ["rosgraph_msgs/msg/Clock"], (
        f"/clock has the types {types}; its readers (node, type): {readers}"
    )


@pytest.fixture
def clock_listener(ros_env):
    """Starts helpers/clock_listener.py; killed by its pid at teardown (stopped or not)."""
    procs = []

    def start():
        p = subprocess.Popen([sys.executable, str(HELPERS / "clock_listener.py")], env=ros_env,
                             stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, start_new_session=True)
        procs.append(p)
        return p

    try:
        yield start
    finally:
        for p in procs:
            if p.poll() is None:
                os.kill(p.pid, signal.SIGKILL)
            p.wait(timeout=5)
        assert all(not is_alive(p.pid) for p in procs)


def read_line(p, run) -> str:
    """The listener's first line; "" if it or the launcher ended first (or HANG_S passed)."""
    deadline = time.monotonic() + HANG_S
    while p.poll() is None and run.popen.poll() is None and time.monotonic() < deadline:
        ready, _, _ = select.select([p.stdout], [], [], 0.2)
        if ready:
            return p.stdout.readline().decode().strip()
    return ""


def test_stalled_clock_reader_does_not_stop_the_plant(ros, launch, clock_listener):
    """A /clock reader that stops reading (a suspended `ros2 topic echo`, a node paused in
    a debugger) must not stop the simulation: /clock is best effort, so nothing waits for
    its acknowledgements."""
    from suspension_msgs.msg import CarState

    run = launch(["--duration-s", "60"])
    # The rclpy participants join a running graph (see Launch.wait_graph_matched).
    assert run.wait_graph_matched(), "the graph did not come together:\n" + run.diagnostics()
    probe = ros.node("stall_probe")
    rec = Recorder(probe)
    rec.subscribe("/car_state", CarState)
    ros.start_spinning()
    listener = clock_listener()
    line = read_line(listener, run)
    assert line.startswith("ready "), f"clock listener: {line!r}\n" + run.diagnostics()
    os.kill(listener.pid, signal.SIGSTOP)
    stopped_at = len(rec.raw["/car_state"])
    target = stopped_at + 12_000
    t0 = time.monotonic()
    # A plant held back by the stalled reader stops stepping; the other nodes then fail on
    # their step timeout and the launcher exits: the wait ends on either event, whatever
    # the machine's speed.
    run.wait_for(lambda: len(rec.raw["/car_state"]) >= target)
    steps = len(rec.raw["/car_state"])
    print(f"listener stopped at car state {stopped_at}; {steps} car states "
          f"{time.monotonic() - t0:.1f} s later; launcher exit {run.popen.poll()}")
    assert run.popen.poll() is None, (
        f"the graph stopped {steps - stopped_at} steps after the /clock reader stalled:\n"
        + run.diagnostics()
    )
    assert steps >= target, f"the plant stalled at car state {steps}:\n" + run.diagnostics()
