"""When the graph stops, the launcher names the root cause, not the node that timed out
first: a stopped (SIGSTOP) node within the step timeout, a --without node nobody
replaced, and a played bag shorter than the run (said by the player). The step and start
timeouts are shortened here (graph.step_timeout_s, graph.start_timeout_s) to keep the
tests short; README gives the defaults."""

from __future__ import annotations

import json
import re
import signal
import time

from helpers.params import value
from helpers.procs import NODES, ProcessHandle, finished_line, is_alive
from test_faults import wait_running


def root_cause(err: str) -> str:
    m = re.search(r"^sim\.sh: root cause: (.*)$", err, re.M)
    assert m, f"no root cause line in:\n{err}"
    return m.group(1)


def test_a_stopped_damper_is_named_within_the_step_timeout(launch):
    run = launch(["--duration-s", "120", "--set", "graph.step_timeout_s:=3"])
    pids = wait_running(run)
    damper = ProcessHandle("damper", pids["damper"])
    assert damper.signal(signal.SIGSTOP), run.diagnostics()
    t0 = time.monotonic()
    try:
        # The cause is named when the first wait runs out (3 s after the last message);
        # the teardown of a stopped process afterwards takes the launcher's grace period.
        named = run.wait_for(lambda: "root cause:" in run.stderr())
        took = time.monotonic() - t0
        rc = run.wait()
    finally:
        damper.signal(signal.SIGCONT)
        damper.close()
    err = run.stderr()
    print(f"root cause named {took:.1f} s after SIGSTOP; launcher exit {rc}; stderr:\n{err}")
    assert named, err
    assert rc not in (None, 0), rc
    cause = root_cause(err)
    # "is stopped": found while the damper was still stopped, before the teardown that
    # follows the first failure (SIGTERM, then SIGKILL after the grace period) ended it.
    assert re.match(rf"damper \(pid {pids['damper']}\) is stopped", cause), cause
    # Named within the step timeout: on the first failure, and that failure is a wait of
    # the shortened step timeout (3 s) that ran out, not the start timeout or a later one.
    failed = re.search(r"^sim\.sh: node (\w+) \(pid \d+\) (?:exited with status|was killed)", err, re.M)
    assert failed and err.index("root cause:") < failed.start(), err
    assert failed.group(1) != "damper", err
    assert re.search(r"within 3 s\b", run.log(failed.group(1))), (
        f"{failed.group(1)} did not fail on the 3 s step timeout:\n{run.log(failed.group(1))[-1500:]}")
    left = {n: p for n, p in run.pids().items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_a_missing_replacement_is_said_as_such(launch):
    run = launch(["--duration-s", "5", "--without", "controller", "--set", "graph.start_timeout_s:=4"])
    rc = run.wait()
    err = run.stderr()
    print(f"launcher exit {rc}; stderr:\n{err}")
    assert rc not in (None, 0), rc
    cause = root_cause(err)
    assert "--without controller was given and no controller elsewhere" in cause, cause


def test_a_played_bag_shorter_than_the_run_is_said_by_the_player(launch, tmp_path):
    bag = tmp_path / "short"
    first = launch(["--duration-s", "3", "--record", str(bag)], name="record")
    assert first.wait() == 0, first.diagnostics()
    run = launch(["--duration-s", "5", "--without", "road_generator", "--play", str(bag),
                  "--topics", "road_profile"], name="play")
    rc = run.wait()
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
    the graph's wire check on the damper force may stop it one step earlier (that step is
    what tells "at once" on any machine, not the wall time the run took). A tyre of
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
    rc = run.wait()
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


def pause_in_turn(run, handles: dict[str, ProcessHandle], pause_s: float,
                  gap_s: float) -> tuple[int, tuple[str, int] | None]:
    """Stops each node for pause_s (SIGSTOP, then SIGCONT), in turn, gap_s apart, until the
    launcher exits or a node's process is found ended. Returns how many pauses were made
    and, when a node's process ended first, (that node, the pauses made until then). The
    signals go through pidfds: a node that ended is seen as such (never a
    ProcessLookupError, never a signal to a process that got its pid since). Every stopped
    node is continued, also on failure."""
    pauses = 0
    try:
        while run.popen.poll() is None:
            for node in NODES:
                if run.popen.poll() is not None:
                    break
                h = handles[node]
                if h.exited() or not h.signal(signal.SIGSTOP):
                    return pauses, (node, pauses)
                try:
                    time.sleep(pause_s)
                finally:
                    h.signal(signal.SIGCONT)
                if h.exited():
                    # It ended while stopped (only SIGKILL ends a stopped process) or at once
                    # after: not a pause it survived.
                    return pauses, (node, pauses)
                pauses += 1
                time.sleep(gap_s)
    finally:
        for h in handles.values():
            h.signal(signal.SIGCONT)  # False for a process that is gone: nothing to continue
    return pauses, None


def test_pauses_shorter_than_the_step_timeout_never_kill_a_lockstep_graph(launch):
    """Every node stopped for 0.3 s in turn, again and again until the run ends: the run
    finishes and is bit-identical to simulate. (Before nodes/src/os_shim.rs, RustDDS's event
    loop ended on the EINTR that epoll returns after a stop and a continue: 3 of 4 such runs
    died.)

    The pauses go on until the launcher exits, so the last ones meet the end of the run:
    a node may have finished its steps and exited (a normal end: it logged that it ran
    every step, and exits 0) between the launcher's poll() and the next SIGSTOP. That is
    told from a node killed by a pause or failing on its own, which never logs it ran every
    step; such a node fails the test, as does any non-zero exit (the launcher exits 0 only
    when every node did)."""
    from test_namespaces import INDICES, in_process

    # A pause stalls the whole graph (every node is on the step's path), so the graph
    # advances only in the gaps: about steps / (steps/s x gap) pauses are made, at least 8
    # up to 8333 steps/s between pauses (about 3 times this machine's idle speed, in the
    # dev build), more on a slower or loaded machine.
    duration_s, pause_s, gap_s = 20.0, 0.3, 0.3
    steps = round(duration_s / 0.001)
    run = launch(["--duration-s", repr(duration_s), "--json"])
    pids = wait_running(run)
    handles = {n: ProcessHandle(n, pids[n]) for n in NODES}
    try:
        pauses, ended = pause_in_turn(run, handles, pause_s, gap_s)
    finally:
        for h in handles.values():
            h.close()
    rc = run.wait()
    print(f"{pauses} pauses; ended first: {ended}; launcher exit {rc}")
    if ended is not None:
        node, made = ended
        assert finished_line(node, steps).search(run.log(node)), (
            f"{node} (pid {pids[node]}) ended after {made} pauses without having run its {steps} "
            f"steps: it died in the middle of the run\n" + run.diagnostics())
    unfinished = [n for n in NODES if not finished_line(n, steps).search(run.log(n))]
    assert rc == 0, f"nodes that did not run every step: {unfinished}\n" + run.diagnostics()
    plant = [line for line in run.log("quarter_car").splitlines() if "finished" in line]
    assert pauses >= 8, (f"only {pauses} pauses: the run ended before the test could pause each "
                         f"node twice ({plant}); lengthen the run")
    graph = json.loads(run.stdout())
    ref = in_process(1, duration_s)
    for key in INDICES:
        assert graph[key] == ref[key], f"{key}: graph {graph[key]!r} != in-process {ref[key]!r}"


def test_a_paused_real_time_plant_goes_on_exchanging(launch):
    """In real time a paused node misses its ticks but its DDS traffic resumes: the plant
    goes on receiving damper states after its pauses. (With the EINTR bug, the plant's DDS
    thread ended at its first pause: it ran its ticks to the end on the force it held and
    measured no loop latency after it.)

    The reference is the run's own clock: before a moment T, the damper can have published
    at most one damper state per timer tick since the plant's "graph matched" (it answers car
    states, which the plant publishes from then on, on a timer of that period). The plant
    must have received more than that bound at the end of the last pause: some damper
    states it took were published after it. This holds on any machine, however loaded: a
    slower damper only publishes fewer, the bound counts the most it can."""
    h = value("simulation.yaml", "/**", "control_period_s")
    duration_s = 8
    run = launch(["--duration-s", str(duration_s), "--mode", "realtime"])
    # The last moment the plant's log did not yet say "graph matched": the plant's first
    # car state, and so the damper's first state, comes after it.
    before_matched = [time.monotonic()]

    def matched() -> bool:
        now = time.monotonic()
        if "graph matched" in run.log("quarter_car"):
            return True
        before_matched[0] = now
        return False

    assert run.wait_for(matched), "the graph did not come up:\n" + run.diagnostics()
    pids = wait_running(run)
    plant = ProcessHandle("quarter_car", pids["quarter_car"])
    pauses, continued_at = 0, None
    try:
        for _ in range(3):
            time.sleep(1.0)
            assert plant.signal(signal.SIGSTOP) and not plant.exited(), run.diagnostics()
            time.sleep(0.3)
            plant.signal(signal.SIGCONT)
            continued_at = time.monotonic()
            pauses += 1
    finally:
        plant.signal(signal.SIGCONT)
        plant.close()
    rc = run.wait()
    assert pauses == 3
    assert rc == 0, run.diagnostics()
    latency = json.loads((run.run_dir / "latency.json").read_text())
    # A tokio interval with MissedTickBehavior::Skip fires once per period slot, the first
    # late one at once: at most (window / period) + 2 ticks in a window.
    bound = (continued_at - before_matched[0]) / h + 2
    print(f"launcher exit {rc}; latency {latency}; damper states published before the end of "
          f"the last pause: at most {bound:.0f}")
    assert latency["samples"] <= round(duration_s / h), latency
    assert latency["samples"] > bound, (
        f"the plant received {latency['samples']} damper states, no more than the damper can "
        f"have published before the end of its last pause ({bound:.0f}): its DDS traffic "
        "did not resume after a pause")
