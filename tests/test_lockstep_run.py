"""A whole lockstep run watched by an rclpy probe (graph.observers:=1): every message of
every data topic, in order, stamped in sim time; the launcher's indices are bit-identical
to the in-process runner's, and the probe's own recomputation from what it received
agrees with them."""

from __future__ import annotations

import json
import math
import subprocess
import time

from helpers.params import value
from helpers.procs import BIN_DIR, ROOT
from helpers.rosprobe import MatchedBefore, Recorder, best_effort_qos, stamp_ns

DURATION_S = 6
SEED = 5
H = 0.001
N = 6000  # DURATION_S / H
INDICES = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w")
# ISO 2631-1 Wk comfort and VDV: the same samples through the same filter in both.
ISO_INDICES = ("comfort_wk_ms2", "vdv_m_s175")


def test_lockstep_run(ros, launch):
    from rosgraph_msgs.msg import Clock
    from suspension_msgs.msg import CarState, DamperCommand, DamperState, DamperStroke, RoadProfile

    h = value("simulation.yaml", "/**", "control_period_s")
    assert h == H
    settle = value("simulation.yaml", "/**", "settle_time_s")
    assert settle == 3.0

    probe = ros.node("lockstep_probe")
    rec = Recorder(probe)
    topics = {
        "/road_profile": RoadProfile,
        "/car_state": CarState,
        "/damper_stroke": DamperStroke,
        "/damper_command": DamperCommand,
        "/damper_state": DamperState,
    }
    for t, ty in topics.items():
        rec.subscribe(t, ty)
    # /clock is best effort, keep last 1 (ROS's clock QoS): a best-effort reader.
    rec.subscribe("/clock", Clock, best_effort_qos(depth=20_000))
    ros.start_spinning()

    t0 = time.monotonic()
    run = launch(["--duration-s", str(DURATION_S), "--seed", str(SEED), "--json",
                  "--set", "graph.observers:=1"])
    clock_early = MatchedBefore(rec.subscriptions["/clock"], lambda: "graph matched" in run.log("quarter_car"))
    rc = run.wait()
    clock_matched_before_step_0 = clock_early.stop()
    wall = time.monotonic() - t0
    rec.drain(expect={t: N for t in topics})
    counts = rec.counts()
    print(f"launcher exit {rc} after {wall:.1f} s; probe counts {counts}")
    assert not ros.spin_errors, ros.spin_errors
    assert rc == 0, run.diagnostics()

    # Every message of every data topic, steps 0..N-1 in order, stamped t_k = k h.
    for t in topics:
        msgs = rec.messages(t)
        assert len(msgs) == N, f"{t}: {len(msgs)} messages, expected {N}"
        steps = [m.step for m in msgs]
        assert steps == list(range(N)), f"{t}: steps not 0..{N - 1} in order (first bad index "\
            f"{next(i for i, s in enumerate(steps) if s != i)})"
        ns = [stamp_ns(m.header.stamp) for m in msgs]
        assert all(b > a for a, b in zip(ns, ns[1:])), f"{t}: stamps not strictly increasing"
        bad = [(m.step, m.header.stamp.sec, m.header.stamp.nanosec) for m in msgs
               if stamp_ns(m.header.stamp) != m.step * 1_000_000]
        assert not bad, f"{t}: stamps differ from step*1 ms: {bad[:5]}"

    clocks = [stamp_ns(m.clock) for m in rec.messages("/clock")]
    # The plant sends a best-effort reader the ticks published once it matched: a probe
    # that matched before step 0 was sent all of them and must have some. One that found
    # the plant's writer only later (Fast DDS was seen to learn of RustDDS's writers tens
    # of seconds late on a busy machine: README, "Known limitations"; the reliable topics
    # are repaired from their history, /clock is not) may have none, on any machine.
    print(f"the probe's /clock reader matched the plant's writer before step 0: {clock_matched_before_step_0}")
    if clock_matched_before_step_0:
        assert clocks, "no /clock message, although the probe's /clock reader matched the plant's writer before step 0"
    assert all(b > a for a, b in zip(clocks, clocks[1:])), "/clock not strictly increasing"
    assert all(c % 1_000_000 == 0 for c in clocks), "/clock not on the step grid"
    assert set(clocks) <= set(range(0, N * 1_000_000, 1_000_000)), "/clock outside the run"
    # Best effort promises no delivery: what reaches the probe depends on how often its
    # DDS receive thread got a core (a loaded 2-core machine lost 38 % of the ticks at the
    # probe's socket while every reliable topic was repaired). What the plant does is
    # exact: one tick per step, which its log states.
    print(f"/clock: {len(clocks)} of {N} ticks reached the best-effort probe")
    assert f"published {N} /clock samples, one per step" in run.log("quarter_car"), (
        run.log("quarter_car")[-2000:])

    # The launcher's JSON.
    out = json.loads(run.stdout())
    for key in (*INDICES, "steps", "seed"):
        assert key in out, f"{key} missing from {out}"
    assert out["steps"] == N
    assert out["seed"] == SEED

    # Bit-identical to the in-process runner.
    ref = subprocess.run(
        [str(BIN_DIR / "damp-by-wire"), "simulate", "--duration-s", str(DURATION_S),
         "--seed", str(SEED), "--json"],
        cwd=str(ROOT), capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL,
    )
    assert ref.returncode == 0, ref.stderr
    ref = json.loads(ref.stdout)
    for key in (*INDICES, *ISO_INDICES):
        assert out[key] == ref[key], f"{key}: graph {out[key]!r} != in-process {ref[key]!r}"

    # The probe's own indices from the car and damper states it received.
    cars = rec.messages("/car_state")
    dampers = rec.messages("/damper_state")
    used = [k for k in range(N) if k * h + 1e-12 >= settle]
    assert len(used) == 3000
    rms = lambda xs: math.sqrt(math.fsum(x * x for x in xs) / len(xs))  # noqa: E731
    mine = {
        "comfort_ms2": rms([cars[k].sprung_acceleration_m_s2 for k in used]),
        "road_holding_mm": 1000.0 * rms([cars[k].tyre_deflection_m for k in used]),
        "travel_mm": 1000.0 * rms([cars[k].suspension_deflection_m for k in used]),
        "power_w": math.fsum(dampers[k].drive_power_w for k in used) / len(used),
    }
    print("launcher:", {k: out[k] for k in INDICES})
    print("probe:   ", mine)
    for key in INDICES:
        rel = abs(mine[key] - out[key]) / abs(out[key])
        assert rel <= 1e-9, f"{key}: probe {mine[key]!r} vs launcher {out[key]!r} (rel {rel:.3g})"
        assert out[key] > 0.0, f"{key} is {out[key]}"
