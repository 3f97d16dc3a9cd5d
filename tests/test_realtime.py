"""Real-time mode: wall-clock timers, the loop latency measured by the plant."""

from __future__ import annotations

import json
import math
import os
import re
import signal
import time

from helpers.rosprobe import deep_qos


def test_realtime(launch):
    """A real-time run reports its loop latency: measured (samples from the run), finite,
    ordered (0 < median <= p99 <= max), within the run (no loop can take longer than the
    plant's loop ran: a latency in the wrong unit, or from a sim-time stamp, is beyond it),
    shown by the launcher as written in latency.json, with the timer ticks skipped counted
    and warned about. How short the latency is depends on the machine and its load: that
    figure is scripts/bench-graph.sh's (README, "Figures measured here")."""
    duration_s = 5
    steps = round(duration_s / 0.001)
    run = launch(["--mode", "realtime", "--duration-s", str(duration_s)])
    rc = run.wait()
    out = run.stdout()
    print(out)
    assert rc == 0, run.diagnostics()
    for label in ("comfort", "road holding", "travel", "drive power"):
        assert re.search(rf"^{label}\s.*\d", out, re.M), f"no {label} line in:\n{out}"
    assert "realtime" in out
    shown = re.search(
        r"^loop latency \(real time\) +median (\d+\.\d{3}) ms, p99 (\d+\.\d{3}) ms, max (\d+\.\d{3}) ms "
        r"over (\d+) samples; (\d+) timer ticks skipped$",
        out,
        re.M,
    )
    assert shown, f"no loop latency line in:\n{out}"
    lat = json.loads((run.run_dir / "latency.json").read_text())
    print("latency.json:", lat)
    quantiles = (lat["median_s"], lat["p99_s"], lat["max_s"])
    assert all(isinstance(q, float) and math.isfinite(q) for q in quantiles), lat
    assert 0.0 < lat["median_s"] <= lat["p99_s"] <= lat["max_s"], lat
    assert isinstance(lat["samples"], int) and 0 < lat["samples"] <= steps, lat
    # The plant's own wall time of its loop (from just before its first car state to its
    # last step): every latency is the age of a car state stamped in it, taken in it.
    finished = re.search(rf"finished {steps} steps in ([0-9.]+) s wall", run.log("quarter_car"))
    assert finished, run.log("quarter_car")[-1500:]
    loop_s = float(finished.group(1))
    assert lat["max_s"] <= loop_s + 0.001, (lat, loop_s)
    # Reported: the launcher's line is latency.json's, to the digits shown.
    for got, want in zip(shown.groups()[:3], quantiles):
        assert abs(float(got) - want * 1e3) <= 0.0005 + 1e-9, (shown.group(0), lat)
    assert (int(shown.group(4)), int(shown.group(5))) == (lat["samples"], lat["skipped_ticks"]), (shown.group(0), lat)
    assert isinstance(lat["skipped_ticks"], int) and lat["skipped_ticks"] >= 0, lat
    warned = "timer ticks skipped" in run.log("quarter_car")
    assert warned == (lat["skipped_ticks"] > 0), (lat, run.log("quarter_car")[-1500:])


def test_realtime_counts_the_ticks_a_stalled_plant_skipped(launch):
    """A plant stopped for 0.3 s (SIGSTOP, then SIGCONT) misses 300 ticks of its 1 ms timer:
    it must say so (sim time then lags the wall clock by as much), not hide it."""
    run = launch(["--mode", "realtime", "--duration-s", "4"])
    ok = run.wait_for(lambda: "quarter_car" in run.pids() and "graph matched" in run.log("quarter_car"))
    assert ok, run.diagnostics()
    time.sleep(0.5)
    plant = run.pids()["quarter_car"]
    os.kill(plant, signal.SIGSTOP)
    time.sleep(0.3)
    os.kill(plant, signal.SIGCONT)
    rc = run.wait()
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
    rc = run.wait()
    log = run.log("damper")
    print(f"launcher exit {rc}; {len(kinds)} commands sent, kinds {set(kinds)}\n{log}")
    assert rc == 0, run.diagnostics()
    assert len(kinds) > 100 and set(kinds) == {DamperCommand.KIND_CURRENT}, kinds[:5]
    assert "does not fit this damper" not in log, log


def _busy_loops(n: int) -> list:
    """`n` processes that spin, each pinned to its own core (the machine's first n)."""
    import subprocess
    import sys

    cores = sorted(os.sched_getaffinity(0))
    procs = []
    for i in range(n):
        code = f"import os; os.sched_setaffinity(0, {{{cores[i % len(cores)]}}})\nwhile True: pass"
        procs.append(subprocess.Popen([sys.executable, "-c", code]))
    return procs


def test_under_load_the_loop_reads_the_newest_sample_and_the_recorder_keeps_every_one(ros, launch, tmp_path):
    """Real time with every core busy (a spinning process pinned to each): the loop's own
    readers (the plant's of /damper_state and /road_profile, the damper's of /damper_stroke
    and /damper_command, the controller's of /car_state) ask for best effort, as ROS's
    sensor-data QoS, so that none waits for the repair of a stale sample; the recorder
    asks for reliable delivery and its bag holds every car state the plant published, one
    per step, none missing. No wall-clock bound: the latency under load is reported, not
    judged. The busy loops are killed by their own pids, also on failure."""
    from rclpy.qos import ReliabilityPolicy

    duration_s = 4
    steps = round(duration_s / 0.001)
    bag = tmp_path / "loaded"
    busy = _busy_loops(len(os.sched_getaffinity(0)))
    try:
        probe = ros.node("qos_probe")
        ros.start_spinning()
        run = launch(["--mode", "realtime", "--duration-s", str(duration_s), "--record", str(bag)])
        # Each loop topic has two readers: the loop's node and the recorder. rclpy does not
        # always learn which RustDDS participant is which node (test_graph_names), so the
        # readers are told apart by what they ask for.
        loop_topics = ["/damper_state", "/road_profile", "/damper_stroke", "/damper_command", "/car_state"]
        seen: dict[str, list] = {}

        def endpoints_known() -> bool:
            for topic in loop_topics:
                seen[topic] = sorted(i.qos_profile.reliability
                                     for i in probe.get_subscriptions_info_by_topic(topic))
            return all(len(seen[t]) >= 2 for t in loop_topics)

        assert run.wait_for(endpoints_known, interval_s=0.1), (seen, run.diagnostics())
        rc = run.wait()
        assert rc == 0, run.diagnostics()
    finally:
        for p in busy:
            p.kill()
            p.wait()
    print("subscriptions:", seen)
    for topic in loop_topics:
        assert seen[topic] == sorted([ReliabilityPolicy.BEST_EFFORT, ReliabilityPolicy.RELIABLE]), (topic, seen[topic])
    import yaml

    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    print("message counts:", counts)
    assert counts["/car_state"] == steps, counts
    lat = json.loads((run.run_dir / "latency.json").read_text())
    print("latency.json under load:", lat)
    assert math.isfinite(lat["p99_s"]) and lat["samples"] > 0, lat
