"""An rclpy controller in the controller's place, commanding the MRD a current step of
1.5 A at t = 1 s: the coil current follows its first-order lag, the force follows eq 1
with the reported state, and the field makes the force larger."""

from __future__ import annotations

import math

import numpy as np

from helpers.params import value
from helpers.procs import wait_until
from helpers.rosprobe import Recorder, best_effort_qos, deep_qos

H = 0.001
DURATION_S = 4
N = 4000
STEP_AT_S = 1.0
CURRENT_A = 1.5


def mrd(key: str):
    return value("damper.yaml", "damper", f"mrd.{key}")


def demand(k: int) -> float:
    return CURRENT_A if k * H >= STEP_AT_S - 1e-12 else 0.0


def eq1(x, v, z, i):
    """Eq 1 of the MRD model with the parameters of params/damper.yaml."""
    a0, a1 = mrd("hysteretic_force_n_at_0a"), mrd("hysteretic_force_n_per_a")
    c00, c01 = mrd("viscous_damping_n_s_per_m_at_0a"), mrd("viscous_damping_n_s_per_m_per_a")
    k00, k01 = mrd("stiffness_n_per_m_at_0a"), mrd("stiffness_n_per_m_per_a")
    return (a0 + a1 * i) * z + (c00 + c01 * i) * v + (k00 + k01 * i) * x + mrd("gas_force_n")


def run_outside_controller(ros, launch):
    """Runs the graph with the rclpy controller; returns the recorded arrays."""
    from rosgraph_msgs.msg import Clock
    from suspension_msgs.msg import CarState, DamperCommand, DamperState, RoadProfile

    assert value("simulation.yaml", "/**", "control_period_s") == H
    assert CURRENT_A <= mrd("max_current_a")

    probe = ros.node("controller_probe")
    rec = Recorder(probe)
    rec.subscribe("/damper_state", DamperState)
    rec.subscribe("/car_state", CarState)
    # graph.observers:=1 makes every publisher of the graph wait for one more reader: the
    # road generator's and the plant's /clock too.
    rec.subscribe("/road_profile", RoadProfile)
    # Best effort: this test needs nothing of /clock, and a reliable /clock reader that
    # falls behind (or never matches) stops the plant after 8192 steps
    # (test_clock.py::test_stalled_clock_reader_does_not_stop_the_plant).
    rec.subscribe("/clock", Clock, best_effort_qos())

    ctl = ros.node("outside_controller")
    pub = ctl.create_publisher(DamperCommand, "/damper_command", deep_qos())
    sent = []
    errors = []

    def on_state(state):
        try:
            k = state.step
            if sent and k != sent[-1] + 1:
                errors.append(f"car_state step {k} after {sent[-1]}")
            cmd = DamperCommand()
            cmd.header.stamp = state.header.stamp
            cmd.step = k
            cmd.kind = DamperCommand.KIND_CURRENT
            cmd.current_demand_a = demand(k)
            cmd.pressure_demand_pa = 0.0
            cmd.desired_force_n = math.nan
            pub.publish(cmd)
            sent.append(k)
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(repr(e))

    ros.start_spinning()
    run = launch(["--without", "controller", "--damper", "mrd", "--duration-s", str(DURATION_S),
                  "--set", "graph.observers:=1"])
    # The publisher first; once the damper reads it, the car states.
    assert wait_until(lambda: pub.get_subscription_count() >= 1, 20.0), \
        "the damper never subscribed to /damper_command:\n" + run.diagnostics()
    ctl.create_subscription(CarState, "/car_state", on_state, deep_qos())

    rc = run.wait(90.0)
    rec.drain(quiet_s=1.0)
    print(f"launcher exit {rc}; commands sent {len(sent)}; probe counts {rec.counts()}")
    assert not errors, errors[:5]
    assert rc == 0, run.diagnostics()
    assert sent == list(range(N))
    ds = rec.messages("/damper_state")
    cs = rec.messages("/car_state")
    assert [m.step for m in ds] == list(range(N))
    assert [m.step for m in cs] == list(range(N))
    assert all(m.kind == DamperState.KIND_MRD for m in ds)
    f0 = mrd("gas_force_n")
    assert all(m.static_force_n == f0 for m in ds)
    return {
        "t": np.arange(N) * H,
        "i": np.array([m.current_a for m in ds]),
        "z": np.array([m.hysteresis_z for m in ds]),
        "force": np.array([m.force_n for m in ds]),
        "x": np.array([m.suspension_deflection_m for m in cs]),
        "v": np.array([m.suspension_velocity_m_s for m in cs]),
        "a": np.array([m.sprung_acceleration_m_s2 - m.unsprung_acceleration_m_s2 for m in cs]),
    }


def force_residual(d, end_x, end_v):
    """max |force_n(k) - (F_k + F_k+1)/2| over t_k > 0.1 s, with eq 1 at t_k from the
    reported states and at t_k+1 on the given stroke end; also the step and the r.m.s."""
    t, i, z, force = d["t"], d["i"], d["z"], d["force"]
    start = eq1(d["x"][:-1], d["v"][:-1], z[:-1], i[:-1])
    end = eq1(end_x, end_v, z[1:], i[1:])
    trapezoid = 0.5 * (start + end)
    rms_force = math.sqrt(float(np.mean(force**2)))
    sel = t[:-1] > 0.1
    diff = np.abs(force[:-1] - trapezoid)
    worst = int(np.flatnonzero(sel)[np.argmax(diff[sel])])
    return diff[worst], worst, rms_force, float(diff[sel].mean()), trapezoid


def test_outside_controller(ros, launch):
    d = run_outside_controller(ros, launch)
    t, i_meas, force = d["t"], d["i"], d["force"]
    tau = mrd("coil_time_constant_s")
    assert tau == 0.010

    # (a) the coil current at t_k: i(t) = 1.5 (1 - exp(-(t - 1)/tau)) after the step.
    i_exp = np.where(t >= STEP_AT_S - 1e-12, CURRENT_A * (1.0 - np.exp(-(t - STEP_AT_S) / tau)), 0.0)
    i_err = np.abs(i_meas - i_exp)
    worst = int(np.argmax(i_err))
    print(f"coil current: max |error| {i_err.max():.3e} A at step {worst} "
          f"(measured {i_meas[worst]!r}, expected {i_exp[worst]!r}); i(4 s) = {i_meas[-1]:.9f} A")
    assert i_err.max() < 1e-6, f"coil current off by {i_err.max():.3e} A at step {worst}"

    # (b) eq 1: force_n of step k is the mean over [t_k, t_k+1] of eq 1 along the stroke
    # the damper integrates on (README, lockstep step 4): x + v tau + a tau^2/2 from the
    # car state of step k, a = sprung - unsprung acceleration. Trapezoid of its ends.
    h = H
    end_x = d["x"][:-1] + d["v"][:-1] * h + 0.5 * d["a"][:-1] * h * h
    end_v = d["v"][:-1] + d["a"][:-1] * h
    err, k, rms_force, mean_err, trap = force_residual(d, end_x, end_v)
    print(f"force vs eq 1 on the damper's stroke: max |difference| {err:.3f} N at step {k} = "
          f"{100 * err / rms_force:.3f} % of the r.m.s. force {rms_force:.1f} N; mean {mean_err:.3f} N")
    assert err < 0.02 * rms_force, f"step {k}: force_n {force[k]} vs eq 1 trapezoid {trap[k]}"

    # (c) the field makes the force stronger.
    f0 = mrd("gas_force_n")
    dyn = force - f0
    before = math.sqrt(float(np.mean(dyn[(t >= 0.1) & (t < STEP_AT_S)] ** 2)))
    after = math.sqrt(float(np.mean(dyn[t >= STEP_AT_S + 5 * tau] ** 2)))
    print(f"dynamic force r.m.s.: {before:.1f} N before the step, {after:.1f} N after")
    assert after > before, f"force r.m.s. {after} N after the step, {before} N before"

