"""Real-time mode: wall-clock timers, the loop latency measured by the plant."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import time

from helpers.procs import wait_until
from helpers.rosprobe import deep_qos


def test_realtime(launch):
    run = launch(["--mode", "realtime", "--duration-s", "5"])
    rc = run.wait(60.0)
    out = run.stdout()
    print(out)
    assert rc == 0, run.diagnostics()
    for label in ("comfort", "road holding", "travel", "drive power"):
        assert re.search(rf"^{label}\s.*\d", out, re.M), f"no {label} line in:\n{out}"
    assert "realtime" in out
    assert re.search(
        r"^loop latency \(real time\) +median \d+\.\d{3} ms, p99 \d+\.\d{3} ms, max \d+\.\d{3} ms over \d+ samples",
        out,
        re.M,
    ), f"no loop latency line in:\n{out}"
    lat = json.loads((run.run_dir / "latency.json").read_text())
    print("latency.json:", lat)
    assert 0.0 < lat["median_s"] <= lat["p99_s"] < 0.1, lat
    assert isinstance(lat["skipped_ticks"], int) and lat["skipped_ticks"] >= 0, lat
    warned = "timer ticks skipped" in run.log("quarter_car")
    assert warned == (lat["skipped_ticks"] > 0), (lat, run.log("quarter_car")[-1500:])


def test_realtime_counts_the_ticks_a_stalled_plant_skipped(launch):
    """A plant stopped for 0.3 s (SIGSTOP, then SIGCONT) misses 300 ticks of its 1 ms timer:
    it must say so (sim time then lags the wall clock by as much), not hide it."""
    run = launch(["--mode", "realtime", "--duration-s", "4"])
    ok = wait_until(lambda: "quarter_car" in run.pids() and "graph matched" in run.log("quarter_car"), 20.0)
    assert ok, run.diagnostics()
    time.sleep(0.5)
    plant = run.pids()["quarter_car"]
    os.kill(plant, signal.SIGSTOP)
    time.sleep(0.3)
    os.kill(plant, signal.SIGCONT)
    rc = run.wait(60.0)
    assert rc == 0, run.diagnostics()
    lat = json.loads((run.run_dir / "latency.json").read_text())
    print("latency.json:", lat)
    assert lat["skipped_ticks"] >= 250, lat
    assert "timer ticks skipped" in run.log("quarter_car")


def test_realtime_no_false_mismatch_warning(ros, launch):
    """Real time, MRD, an rclpy controller that sends only current commands (KIND_CURRENT),
    starting 0.3 s after the first car state (a controller that is slow to start). The
    damper never receives a command of the wrong kind, so it must not warn that one "does
    not fit this damper"."""
    from suspension_msgs.msg import CarState, DamperCommand

    ctl = ros.node("late_controller")
    pub = ctl.create_publisher(DamperCommand, "/damper_command", deep_qos())
    first = []
    kinds = []

    def on_state(state):
        now = time.monotonic()
        if not first:
            first.append(now)
        if now - first[0] < 0.3:
            return
        cmd = DamperCommand()
        cmd.header.stamp = state.header.stamp
        cmd.step = state.step
        cmd.kind = DamperCommand.KIND_CURRENT
        cmd.current_demand_a = 0.5
        cmd.pressure_demand_pa = 0.0
        cmd.desired_force_n = math.nan
        pub.publish(cmd)
        kinds.append(cmd.kind)

    ctl.create_subscription(CarState, "/car_state", on_state, deep_qos())
    ros.start_spinning()
    run = launch(["--mode", "realtime", "--duration-s", "2", "--damper", "mrd",
                  "--without", "controller"])
    rc = run.wait(60.0)
    log = run.log("damper")
    print(f"launcher exit {rc}; {len(kinds)} commands sent, kinds {set(kinds)}\n{log}")
    assert rc == 0, run.diagnostics()
    assert len(kinds) > 100 and set(kinds) == {DamperCommand.KIND_CURRENT}, kinds[:5]
    assert "does not fit this damper" not in log, log
