"""When the graph stops, the launcher names the root cause, not the node that timed out
first: a stopped (SIGSTOP) node within the step timeout, a --without node nobody
replaced, and a played bag shorter than the run (said by the player). The step and start
timeouts are shortened here (graph.step_timeout_s, graph.start_timeout_s) to keep the
tests short; README gives the defaults."""

from __future__ import annotations

import json
import os
import re
import signal
import time

from helpers.procs import NODES, is_alive, wait_until
from test_faults import wait_running


def root_cause(err: str) -> str:
    m = re.search(r"^sim\.sh: root cause: (.*)$", err, re.M)
    assert m, f"no root cause line in:\n{err}"
    return m.group(1)


def test_a_stopped_damper_is_named_within_the_step_timeout(launch):
    run = launch(["--duration-s", "120", "--set", "graph.step_timeout_s:=3"])
    pids = wait_running(run)
    os.kill(pids["damper"], signal.SIGSTOP)
    t0 = time.monotonic()
    try:
        # The cause is named when the first wait runs out (3 s after the last message);
        # the teardown of a stopped process afterwards takes the launcher's grace period.
        named = wait_until(lambda: "root cause:" in run.stderr(), 20.0, 0.05)
        took = time.monotonic() - t0
        rc = run.wait(30.0)
    finally:
        if is_alive(pids["damper"]):
            os.kill(pids["damper"], signal.SIGCONT)
    err = run.stderr()
    print(f"root cause named {took:.1f} s after SIGSTOP; launcher exit {rc}; stderr:\n{err}")
    assert named, err
    assert rc not in (None, 0), rc
    cause = root_cause(err)
    assert re.match(rf"damper \(pid {pids['damper']}\) is stopped", cause), cause
    assert took < 3.0 + 3.0, took
    left = {n: p for n, p in run.pids().items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_a_missing_replacement_is_said_as_such(launch):
    run = launch(["--duration-s", "5", "--without", "controller", "--set", "graph.start_timeout_s:=4"])
    rc = run.wait(60.0)
    err = run.stderr()
    print(f"launcher exit {rc}; stderr:\n{err}")
    assert rc not in (None, 0), rc
    cause = root_cause(err)
    assert "--without controller was given and no controller elsewhere" in cause, cause


def test_a_played_bag_shorter_than_the_run_is_said_by_the_player(launch, tmp_path):
    bag = tmp_path / "short"
    first = launch(["--duration-s", "3", "--record", str(bag)], name="record")
    assert first.wait(120.0) == 0, first.diagnostics()
    run = launch(["--duration-s", "5", "--without", "road_generator", "--play", str(bag),
                  "--topics", "road_profile"], name="play")
    rc = run.wait(60.0)
    err = run.stderr()
    print(f"launcher exit {rc}; stderr:\n{err}")
    assert rc not in (None, 0), rc
    assert "node player" in err, err
    assert re.search(r"is shorter than the run: /road_profile has 3000 messages, the run needs 5000", err), err


def test_readme_timeouts_are_the_parameter_files():
    """README's numbers for the timeouts are params/graph.yaml's."""
    import yaml

    from helpers.procs import ROOT

    graph = yaml.safe_load((ROOT / "params" / "graph.yaml").read_text())["/**"]["ros__parameters"]["graph"]
    readme = (ROOT / "README.md").read_text().replace("\n", " ")
    for key in ("start_timeout_s", "step_timeout_s"):
        m = re.search(rf"`graph\.{key}` \((\d+(?:\.\d+)?) s\)", readme)
        assert m, f"README does not give graph.{key}"
        assert float(m.group(1)) == float(graph[key]), (key, m.group(1), graph[key])


def test_a_diverging_plant_stops_at_once_as_simulate_does(launch):
    """A diverging parameter stops the graph within a step of where simulate stops, naming
    the step and the signal (not a run to the end that fails on its JSON). Both stop on
    the first signal that is non-finite or beyond its physical bound (the same check);
    the graph's wire check on the damper force may stop it one step earlier. A tyre of
    2.6e10 N/m makes the plant's own integration unstable (simulate: step 10, unsprung
    acceleration). The 1e8 N/m this test used before diverged only in the damper's
    hysteresis, whose sub-steps now follow the stroke."""
    from helpers.bags import damp_by_wire

    diverging = ["--set", "quarter_car.tyre_stiffness_n_per_m:=2.6e10", "--duration-s", "5"]
    sim = damp_by_wire("simulate", *diverging)
    assert sim.returncode != 0, sim.stdout
    want = re.search(r"diverged at step (\d+) \(t = [0-9.e+-]+ s\): ([a-z ]+) is", sim.stderr)
    assert want, sim.stderr
    step, signal_name = int(want.group(1)), want.group(2)
    t0 = time.monotonic()
    run = launch(diverging)
    rc = run.wait(60.0)
    took = time.monotonic() - t0
    err = run.stderr()
    print(f"simulate: {want.group(0)}\nlauncher exit {rc} after {took:.1f} s; stderr:\n{err}")
    assert rc not in (None, 0), rc
    assert "node quarter_car" in err, err
    diverged = re.search(r"diverged at step (\d+) \(t = [0-9.e+-]+ s\): ([a-z ]+) is", err)
    refused = re.search(r"refused a message on damper_state: DamperState of step (\d+): field `force_n`", err)
    if diverged:
        assert (int(diverged.group(1)), diverged.group(2)) == (step, signal_name), diverged.group(0)
    else:
        assert refused, err
        assert signal_name == "damper force", signal_name
        assert step - 1 <= int(refused.group(1)) <= step, (refused.group(0), step)
    assert took < 30.0, took


def pause_in_turn(run, pids: dict[str, int], pause_s: float, gap_s: float) -> int:
    """Stops each node for pause_s (SIGSTOP, then SIGCONT), in turn, gap_s apart, until the
    launcher exits; returns how many pauses were made. Every stopped node is continued,
    also on failure."""
    pauses = 0
    try:
        while run.popen.poll() is None:
            for node in NODES:
                if run.popen.poll() is not None:
                    break
                pid = pids[node]
                os.kill(pid, signal.SIGSTOP)
                try:
                    time.sleep(pause_s)
                finally:
                    os.kill(pid, signal.SIGCONT)
                pauses += 1
                time.sleep(gap_s)
    finally:
        for pid in pids.values():
            if is_alive(pid):
                os.kill(pid, signal.SIGCONT)
    return pauses


def test_pauses_shorter_than_the_step_timeout_never_kill_a_lockstep_graph(launch):
    """Every node stopped for 0.3 s in turn, again and again: the run finishes and is
    bit-identical to simulate. (Before nodes/src/os_shim.rs, RustDDS's event loop ended on
    the EINTR that epoll returns after a stop and a continue: 3 of 4 such runs died.)"""
    from test_namespaces import INDICES, in_process

    duration_s = 15.0
    run = launch(["--duration-s", repr(duration_s), "--json"])
    pids = wait_running(run)
    pauses = pause_in_turn(run, pids, 0.3, 0.6)
    rc = run.wait(60.0)
    print(f"{pauses} pauses; launcher exit {rc}")
    assert rc == 0, run.diagnostics()
    assert pauses >= 8, f"only {pauses} pauses: the run ended before the test could pause each node twice"
    graph = json.loads(run.stdout())
    ref = in_process(1, duration_s)
    for key in INDICES:
        assert graph[key] == ref[key], f"{key}: graph {graph[key]!r} != in-process {ref[key]!r}"


def test_a_paused_real_time_plant_goes_on_exchanging(launch):
    """In real time a paused node misses its ticks but its DDS traffic resumes: the plant
    measures a loop latency for every step of the run, the ones after its pauses too."""
    run = launch(["--duration-s", "8", "--mode", "realtime"])
    pids = wait_running(run)
    pauses = 0
    try:
        for _ in range(3):
            time.sleep(1.0)
            os.kill(pids["quarter_car"], signal.SIGSTOP)
            time.sleep(0.3)
            os.kill(pids["quarter_car"], signal.SIGCONT)
            pauses += 1
    finally:
        if is_alive(pids["quarter_car"]):
            os.kill(pids["quarter_car"], signal.SIGCONT)
    rc = run.wait(60.0)
    assert pauses == 3
    assert rc == 0, run.diagnostics()
    latency = json.loads((run.run_dir / "latency.json").read_text())
    print(f"launcher exit {rc}; latency {latency}")
    assert latency["samples"] == 8000, latency
