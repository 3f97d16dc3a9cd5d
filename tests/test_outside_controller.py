"""An rclpy controller in the controller's place, commanding the MRD a current step of
1.5 A at t = 1 s: the coil current follows its first-order lag, the force follows eq 1
with the reported state, and the field makes the force larger."""

from __future__ import annotations

import math

import numpy as np

from helpers.params import value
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
    from suspension_msgs.msg import CarState, DamperCommand, DamperState, DamperStroke, RoadProfile

    assert value("simulation.yaml", "/**", "control_period_s") == H
    assert CURRENT_A <= mrd("max_current_a")

    probe = ros.node("controller_probe")
    rec = Recorder(probe)
    rec.subscribe("/damper_state", DamperState)
    rec.subscribe("/car_state", CarState)
    # graph.observers:=1 makes every publisher of the graph wait for one more reader: the
    # road generator's, the plant's stroke to the damper and /clock too.
    rec.subscribe("/road_profile", RoadProfile)
    rec.subscribe("/damper_stroke", DamperStroke)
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
    assert run.wait_for(lambda: pub.get_subscription_count() >= 1), \
        "the damper never subscribed to /damper_command:\n" + run.diagnostics()
    ctl.create_subscription(CarState, "/car_state", on_state, deep_qos())

    rc = run.wait()
    rec.drain(expect={"/damper_state": N, "/car_state": N})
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


def bouc_wen_rate(z, v):
    """Eq 2 with the shape of params/damper.yaml: dz/dt = A v - beta v |z|^n - gamma |v| z |z|^(n-1)."""
    a, beta = mrd("bouc_wen.a_per_m"), mrd("bouc_wen.beta_per_m")
    gamma, n = mrd("bouc_wen.gamma_per_m"), mrd("bouc_wen.n")
    zn = np.abs(z) ** n
    return a * v - zn * (gamma * np.abs(v) * np.sign(z) + beta * v)


def step_means(d, substeps=200):
    """For every step k: eq 1 averaged over [t_k, t_k+1], and z at t_k+1, integrated here
    (RK4, `substeps` per step: 20 times finer than the damper) from the reported z and
    current at t_k along the stroke the damper integrates on (README, lockstep step 4):
    x + v tau + a tau^2/2 from the car state of step k, a = sprung - unsprung
    acceleration, with the coil lag di/dt = (demand - i)/tau_coil."""
    h = H / substeps
    tau_coil = mrd("coil_time_constant_s")
    x0, v0, acc = d["x"][:-1], d["v"][:-1], d["a"][:-1]
    demand_a = np.array([demand(k) for k in range(len(x0))])

    def rates(t, y):
        z, i = y[0], y[1]
        x, v = x0 + v0 * t + 0.5 * acc * t * t, v0 + acc * t
        return np.array([bouc_wen_rate(z, v), (demand_a - i) / tau_coil, eq1(x, v, z, i)])

    y = np.array([d["z"][:-1], d["i"][:-1], np.zeros_like(x0)])
    for j in range(substeps):
        t = j * h
        k1 = rates(t, y)
        k2 = rates(t + h / 2, y + h / 2 * k1)
        k3 = rates(t + h / 2, y + h / 2 * k2)
        k4 = rates(t + h, y + h * k3)
        y = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y[2] / H, y[0]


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

    # (b) eq 1: force_n of step k is the mean over [t_k, t_k+1] of eq 1, integrated here
    # independently of the damper from the reported state at t_k; the reported z of
    # step k+1 is where eq 2 takes z over the step.
    mean_force, z_end = step_means(d)
    rms_force = math.sqrt(float(np.mean(force**2)))
    sel = np.flatnonzero(t[:-1] > 0.1)
    diff = np.abs(force[:-1] - mean_force)[sel]
    k = int(sel[np.argmax(diff)])
    z_diff = np.abs(d["z"][1:] - z_end)[sel]
    kz = int(sel[np.argmax(z_diff)])
    print(f"force vs eq 1 over the step: max |difference| {diff.max():.3e} N at step {k} = "
          f"{100 * diff.max() / rms_force:.2e} % of the r.m.s. force {rms_force:.1f} N; "
          f"z at the step's end: max |difference| {z_diff.max():.3e} at step {kz}")
    assert diff.max() < 1e-3 * rms_force, \
        f"step {k}: force_n {force[k]} vs eq 1 over the step {mean_force[k]}"
    assert z_diff.max() < 1e-3, f"step {kz + 1}: z {d['z'][kz + 1]} vs eq 2 {z_end[kz]}"

    # (c) the field makes the force stronger.
    f0 = mrd("gas_force_n")
    dyn = force - f0
    before = math.sqrt(float(np.mean(dyn[(t >= 0.1) & (t < STEP_AT_S)] ** 2)))
    after = math.sqrt(float(np.mean(dyn[t >= STEP_AT_S + 5 * tau] ** 2)))
    print(f"dynamic force r.m.s.: {before:.1f} N before the step, {after:.1f} N after")
    assert after > before, f"force r.m.s. {after} N after the step, {before} N before"

