"""An rclpy road node in road_generator's place: a 2 Hz sinusoid under the passive quarter
car; the sprung-mass acceleration's amplitude must match the closed-form transfer
function of eq 11 with the project's parameters."""

from __future__ import annotations

import cmath
import math
import time

import numpy as np

from helpers.params import value
from helpers.procs import HANG_S
from helpers.rosprobe import Recorder, best_effort_qos, deep_qos

H = 0.001
DURATION_S = 12
N = 12000
AMPLITUDE_M = 0.005
FREQ_HZ = 2.0
FIT_FROM_S = 6.0
LEAD_STEPS = 1000


def expected_acceleration_gain(f_hz: float) -> float:
    """|s^2 x1/z0| of the passive quarter car (eq 11) at f_hz."""
    m1 = value("quarter_car.yaml", "quarter_car", "sprung_mass_kg")
    m2 = value("quarter_car.yaml", "quarter_car", "unsprung_mass_kg")
    ks = value("quarter_car.yaml", "quarter_car", "suspension_stiffness_n_per_m")
    kt = value("quarter_car.yaml", "quarter_car", "tyre_stiffness_n_per_m")
    c2 = value("quarter_car.yaml", "quarter_car", "tyre_damping_n_s_per_m")
    c = value("damper.yaml", "damper", "passive.damping_n_s_per_m")
    s = 1j * 2.0 * math.pi * f_hz
    p = c * s + ks
    t = c2 * s + kt
    x1_over_z0 = p * t / ((m1 * s**2 + p) * (m2 * s**2 + p + t) - p**2)
    return abs(s**2 * x1_over_z0)


def fitted_amplitude(times: np.ndarray, ys: np.ndarray, f_hz: float) -> float:
    """Least squares of ys on sin, cos and a constant at f_hz: the sinusoid's amplitude."""
    w = 2.0 * math.pi * f_hz
    a = np.column_stack([np.sin(w * times), np.cos(w * times), np.ones_like(times)])
    coef, *_ = np.linalg.lstsq(a, ys, rcond=None)
    return math.hypot(coef[0], coef[1])


def z0(t: float) -> float:
    return AMPLITUDE_M * math.sin(2.0 * math.pi * FREQ_HZ * t)


def test_outside_road(ros, launch):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from suspension_msgs.msg import CarState, DamperCommand, DamperState, DamperStroke, RoadProfile

    assert value("simulation.yaml", "/**", "control_period_s") == H

    probe = ros.node("road_probe")
    rec = Recorder(probe)
    rec.subscribe("/car_state", CarState)
    # graph.observers:=1 makes every publisher of the graph wait for one more reader:
    # the probe must read all of them, not only /car_state.
    rec.subscribe("/damper_state", DamperState)
    rec.subscribe("/damper_command", DamperCommand)
    rec.subscribe("/damper_stroke", DamperStroke)
    # Best effort: this test needs nothing of /clock, and a reliable /clock reader that
    # falls behind (or never matches) stops the plant after 8192 steps
    # (test_clock.py::test_stalled_clock_reader_does_not_stop_the_plant).
    rec.subscribe("/clock", Clock, best_effort_qos())
    road = ros.node("outside_road")
    pub = road.create_publisher(RoadProfile, "/road_profile", deep_qos())
    ros.start_spinning()

    run = launch(["--without", "road_generator", "--damper", "passive",
                  "--duration-s", str(DURATION_S), "--set", "graph.observers:=1"])
    assert run.wait_for(lambda: pub.get_subscription_count() >= 1), \
        "the plant never subscribed to /road_profile:\n" + run.diagnostics()

    def sample(k: int):
        t = k * H
        m = RoadProfile()
        m.header.stamp = Time(sec=k // 1000, nanosec=(k % 1000) * 1_000_000)
        m.step = k
        m.z0_m = z0(t)
        m.z0_rate_m_s = (z0((k + 1) * H) - z0(t)) / H
        return m

    # All N samples, at most LEAD_STEPS ahead of the last car state the probe has seen
    # (so at most LEAD_STEPS ahead of the plant). The plant's road_profile reader keeps
    # 10000 samples (KEEP_LAST): publishing all 12000 at once overflows it, and the plant
    # then stops on the gap ("/road_profile: expected step 1042, received step 1857").
    # Until all are out or the launcher exits (the plant stops on its step timeout should
    # the probe fall silent); HANG_S only ends a hung test.
    published = 0
    deadline = time.monotonic() + HANG_S
    while published < N and run.popen.poll() is None and time.monotonic() < deadline:
        limit = min(N, len(rec.raw["/car_state"]) + LEAD_STEPS)
        while published < limit:
            pub.publish(sample(published))
            published += 1
        time.sleep(0.002)
    assert published == N, f"published {published} road samples:\n" + run.diagnostics()

    last_sample_at = time.monotonic()
    rc = run.wait()
    rec.drain(expect={"/car_state": N})
    print(f"launcher exit {rc}, {time.monotonic() - last_sample_at:.1f} s after the last road sample; "
          f"probe counts {rec.counts()}")
    assert rc == 0, f"probe counts {rec.counts()}\n" + run.diagnostics()
    cars = rec.messages("/car_state")
    assert [m.step for m in cars] == list(range(N)), f"car states: {len(cars)}"

    times = np.array([m.step * H for m in cars])
    acc = np.array([m.sprung_acceleration_m_s2 for m in cars])
    sel = times >= FIT_FROM_S - 1e-12
    measured = fitted_amplitude(times[sel], acc[sel], FREQ_HZ)
    # The reported acceleration is the mean over the step that ends at t_k.
    x = math.pi * FREQ_HZ * H
    expected = AMPLITUDE_M * expected_acceleration_gain(FREQ_HZ) * math.sin(x) / x
    err = (measured - expected) / expected
    print(f"acceleration amplitude at {FREQ_HZ} Hz: measured {measured:.6f} m/s^2, "
          f"expected {expected:.6f} m/s^2, error {100 * err:+.4f} %")
    assert abs(err) < 0.02, f"amplitude {measured} vs {expected} ({100 * err:+.3f} %)"
