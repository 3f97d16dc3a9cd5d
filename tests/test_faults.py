"""Faults: a node killed, bad parameter files, Ctrl-C. The launcher must fail loudly,
name the culprit, and leave no process behind."""

from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

from helpers.procs import NODES, STOPPED_BY_SIGNAL, ProcessHandle, is_alive, wait_until


def wait_running(run) -> dict[str, int]:
    """Waits until RUN_DIR/pids lists the four nodes and the plant has started stepping
    (or the launcher ended: a graph that does not come up stops on its start timeout)."""
    ok = run.wait_for(
        lambda: set(run.pids()) == set(NODES) and "graph matched" in run.log("quarter_car")
        and bool(run.log("damper")))
    assert ok, "the graph did not come up:\n" + run.diagnostics()
    return run.pids()


def assert_stopped_on_the_launchers_signal(run, nodes) -> None:
    """Each of `nodes` stopped on the SIGTERM the launcher sends when one node fails (its
    log says so), none on a wait of its own that ran out: the launcher acted on the failure
    it saw, before the graph's timeouts could (on any machine, however slow: the verdict is
    what the logs say, not how long it took)."""
    timed_out = run.timed_out()
    assert not timed_out, f"nodes failed on their own timeouts: {timed_out}\n" + run.diagnostics()
    for node in nodes:
        assert STOPPED_BY_SIGNAL.search(run.log(node)), (
            f"{node} did not stop on the launcher's signal:\n{run.log(node)[-1500:]}")


def test_damper_killed(launch):
    run = launch(["--duration-s", "120"])
    pids = wait_running(run)
    assert all(is_alive(p) for p in pids.values()), pids
    os.kill(pids["damper"], signal.SIGKILL)
    t0 = time.monotonic()
    rc = run.wait()
    took = time.monotonic() - t0
    print(f"launcher exit {rc} {took:.2f} s after SIGKILL to the damper")
    assert rc is not None and rc != 0, run.diagnostics()
    err = run.stderr()
    assert f"node damper (pid {pids['damper']}) was killed by signal 9" in err, err
    # Seen at once: the launcher stopped the others on the damper's death, before any of
    # them timed out waiting for it (graph.step_timeout_s).
    assert_stopped_on_the_launchers_signal(run, [n for n in NODES if n != "damper"])
    left = {n: p for n, p in run.pids().items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_damper_stopped_by_sigterm_from_outside(launch):
    """A node stopped by SIGTERM in the middle of a lockstep run has not finished it: it
    exits non-zero, and the launcher fails naming it (not the node that times out next)."""
    run = launch(["--duration-s", "120"])
    pids = wait_running(run)
    os.kill(pids["damper"], signal.SIGTERM)
    rc = run.wait()
    err = run.stderr()
    print(f"launcher exit {rc}; stderr:\n{err}")
    assert rc is not None and rc != 0, run.diagnostics()
    assert "node damper" in err and "stopped by a signal at step" in err, err
    assert_stopped_on_the_launchers_signal(run, NODES)
    left = {n: p for n, p in run.pids().items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_launcher_killed_leaves_no_node(launch):
    """SIGKILL to the launcher (which no trap sees): every node gets SIGTERM from the
    kernel (PR_SET_PDEATHSIG) and stops."""
    run = launch(["--duration-s", "120"])
    pids = wait_running(run)
    # Held by pidfds: the nodes are no children of the test, and once the launcher is gone
    # nothing guards their pids against reuse.
    handles = [ProcessHandle(n, p) for n, p in pids.items()]
    try:
        os.kill(run.pid, signal.SIGKILL)
        assert run.wait() == -signal.SIGKILL
        gone = wait_until(lambda: all(h.exited() for h in handles))
        left = {h.name: h.pid for h in handles if not h.exited()}
    finally:
        for h in handles:
            h.close()
    assert gone, f"nodes still alive after the launcher was killed: {left}"
    # They stopped on the kernel's SIGTERM when the launcher died, in the middle of the run
    # (not at its end: a 120 s run, and a node that outlived the launcher would finish it).
    for node in NODES:
        assert STOPPED_BY_SIGNAL.search(run.log(node)), (
            f"{node} did not stop on a signal when the launcher died:\n{run.log(node)[-1500:]}")


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def assert_bad_file_stops_the_launch(launch, tmp_path, name, text, needles):
    """A --params file with a mistake: the launch fails at once (before any step of the
    run, and not on a timeout), its stderr names every needle and the file, and no process
    is left."""
    path = write(tmp_path, name, text)
    t0 = time.monotonic()
    run = launch(["--duration-s", "5", "--params", str(path)])
    rc = run.wait()
    took = time.monotonic() - t0
    err = run.stderr()
    print(f"launcher exit {rc} after {took:.2f} s; stderr:\n{err}")
    assert rc is not None and rc != 0, run.diagnostics()
    assert "graph matched" not in run.log("quarter_car"), "the run started:\n" + run.diagnostics()
    assert not run.timed_out(), f"failed on a timeout: {run.timed_out()}\n" + run.diagnostics()
    for needle in (*needles, str(path)):
        assert needle in err, f"{needle!r} not in:\n{err}"
    left = {n: p for n, p in run.pids().items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_bad_parameter_value(launch, tmp_path):
    assert_bad_file_stops_the_launch(
        launch, tmp_path, "bad-coil.yaml",
        "damper:\n  ros__parameters:\n    mrd:\n      coil_time_constant_s: -0.01\n",
        ["damper", "mrd.coil_time_constant_s"])


def test_unknown_parameter_key(launch, tmp_path):
    assert_bad_file_stops_the_launch(
        launch, tmp_path, "typo.yaml",
        "quarter_car:\n  ros__parameters:\n    sprung_mas_kg: 300\n",
        ["sprung_mas_kg", "quarter_car"])


def test_sigint(launch):
    run = launch(["--duration-s", "120"])
    pids = wait_running(run)
    os.kill(run.pid, signal.SIGINT)
    t0 = time.monotonic()
    rc = run.wait()
    took = time.monotonic() - t0
    print(f"launcher exit {rc} {took:.2f} s after SIGINT")
    assert rc == 130, f"exit {rc}:\n" + run.diagnostics()
    # Every node stopped on the launcher's SIGTERM (its log says so): none ran on to the end
    # of the run, none needed the SIGKILL that follows the launcher's grace period.
    for node in NODES:
        assert STOPPED_BY_SIGNAL.search(run.log(node)), (
            f"{node} did not stop on the launcher's SIGTERM:\n{run.log(node)[-1500:]}")
    left = {n: p for n, p in pids.items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_a_sensor_effect_the_graph_can_run_runs(launch, tmp_path):
    path = write(tmp_path, "bias.yaml",
                 "quarter_car:\n  ros__parameters:\n    effects:\n      accel_bias:\n        bias_m_s2: 0.1\n")
    run = launch(["--duration-s", "1", "--params", str(path)])
    assert run.wait() == 0, run.diagnostics()


def test_a_misspelled_section_is_refused_before_any_node_starts(launch, tmp_path):
    """Regression: a parameter file with `quater_car:` passed through the whole graph run
    and failed only at the end; simulate refuses it at once. The launcher now validates
    every file with simulate's loader before it starts a node."""
    path = write(tmp_path, "typo.yaml",
                 "quater_car:\n  ros__parameters:\n    sprung_mass_kg: 300.0\n")
    run = launch(["--duration-s", "5", "--params", str(path)])
    t0 = time.monotonic()
    rc = run.wait()
    took = time.monotonic() - t0
    err = run.stderr()
    print(f"launcher exit {rc} after {took:.2f} s; stderr:\n{err}")
    assert rc == 2, run.diagnostics()
    for needle in (str(path), "quater_car", "no node was started"):
        assert needle in err, f"{needle!r} not in:\n{err}"
    assert run.pids() == {}, run.pids()
    assert not any((run.run_dir / f"{n}.log").exists() for n in NODES)


def test_sigint_stops_a_launcher_started_with_sigint_ignored(launch):
    """Regression: a clean-clone run of the suite from a background job (which starts with
    SIGINT ignored, as POSIX has it for a shell without job control) saw test_sigint's
    launcher run to its end: bash cannot trap a signal ignored at its start. The launcher
    now starts itself again with SIGINT at its default, so SIGINT stops it whoever started
    it. Here it is started with SIGINT ignored, as such a job would start it."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        run = launch(["--duration-s", "120"])
    finally:
        signal.signal(signal.SIGINT, previous)
    wait_running(run)
    environ = Path(f"/proc/{run.pid}/environ").read_bytes().split(b"\0")
    assert b"DBW_SIM_SIGINT_RESET=1" in environ, "the launcher did not take the reset path"
    os.kill(run.pid, signal.SIGINT)
    rc = run.wait()
    assert rc == 130, f"exit {rc}:\n" + run.diagnostics()
    left = {n: p for n, p in run.pids().items() if is_alive(p)}
    assert not left, f"still alive after the launcher exited: {left}"


def test_the_watch_loop_runs_no_foreground_command_that_could_swallow_a_sigint():
    """Regression: CI's test_sigint found the launcher running to the end after a SIGINT to
    its pid. Bash defers a trap while a foreground command runs and drops a SIGINT for good
    when that command exits normally ("wait and cooperative exit"); the watch loop read the
    plant's log in a command substitution every second, a window that grows on a loaded
    machine. While the graph runs, the loop may only wait on background jobs (the `wait`
    builtin returns at once on a trapped signal) and read with builtins: no command
    substitution, no pipeline, no foreground sleep."""
    script = (Path(__file__).resolve().parent.parent / "launch-scripts" / "sim.sh").read_text()
    start = script.index('start_ticker\nwhile [ "$remaining" -gt 0 ]; do')
    end = script.index("\ndone\nstop_ticker", start)
    loop = script[start:end]
    body = "\n".join(line for line in loop.splitlines() if not line.lstrip().startswith("#"))
    # A command substitution (arithmetic $((...)) is no command), a pipeline, a sleep.
    # (After a node failed, report_failure may run them: the graph is being stopped.)
    assert not re.search(r"\$\((?!\()", body) and "`" not in body, body
    assert not re.search(r"[^|]\|[^|]", body), body
    assert not re.search(r"(^|[;\s])sleep\s", body), body
    helper = script[script.index("read_progress() {"):script.index("pause() {")]
    assert "$(" not in helper and "|" not in helper.replace("||", ""), helper
    assert re.search(r"pause\(\) \{ sleep \"\$1\" & wait \$!; \}", script)

