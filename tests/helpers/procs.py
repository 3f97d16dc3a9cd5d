"""Starting the launcher (launch-scripts/sim.sh) and making sure nothing it started
survives the test.

Every process is ended by its own pid: the launcher's (from Popen), every pid the launcher
listed in RUN_DIR/pids, and, as a safety net, any process left in the launcher's own
session (start_new_session=True makes the launcher a session leader, and its nodes inherit
the session).
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
LAUNCHER = ROOT / "launch-scripts" / "sim.sh"
BIN_DIR = ROOT / "target" / "debug"
NODES = ("road_generator", "quarter_car", "damper", "controller")

# How long a test waits for an event before it calls the run hung [s]: a guard against a
# test that never ends, never a verdict. Every wait of the tests ends on an event (a line
# in a log, a process's exit, a message), and the graph turns a stall into an exit by its
# own timeouts (graph.start_timeout_s, graph.step_timeout_s), so that a correct run ends
# the wait long before this on any machine, however slow or loaded. What a test asserts
# is what the run did (its exit, its logs, its messages), not how long it took: speed is
# measured by scripts/bench-graph.sh (README, "Figures measured here").
HANG_S = 600.0

# A node's log line saying that one of its own waits ran out (nodes/src/lockstep.rs,
# runtime.rs wait_for_readers/wait_for_writers, road_node.rs, recorder_node.rs): a node
# that failed on a timeout, not on the cause a test provoked.
TIMED_OUT = re.compile(
    r"within [0-9.]+ s|matched (?:readers|writers) after [0-9.]+ s|no message for [0-9.]+ s")

# A node's log line saying that it stopped on SIGINT/SIGTERM (runtime.rs main_with and
# NodeError::StoppedMidRun, the real-time loops' "interrupted", the recorder's "finished on
# a signal"): it exited on the signal, not on a SIGKILL (which leaves no line).
STOPPED_BY_SIGNAL = re.compile(
    r"stopped by a signal (?:before step 0|at step \d+ of \d+|while waiting for the graph)"
    r"|interrupted at step \d+|finished on a signal")


def finished_line(node: str, steps: int) -> re.Pattern:
    """The line a node logs when it has run all `steps` steps of its run (before it lingers
    for late readers and exits 0)."""
    return re.compile({
        "quarter_car": rf"\]: finished {steps} steps in ",
        "road_generator": rf"\]: published {steps} road samples$",
    }.get(node, rf"\]: finished {steps} steps$"), re.M)


def proc_state(pid: int) -> str | None:
    """The state letter of /proc/PID/stat, or None when there is no such process."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError, PermissionError):
        return None
    # comm is in parentheses and may contain spaces: the state follows the last ')'.
    return text[text.rindex(")") + 2]


def is_alive(pid: int) -> bool:
    """True for a running (not zombie, not dead) process."""
    state = proc_state(pid)
    return state is not None and state not in ("Z", "X")


def session_members(sid: int) -> list[int]:
    """Live processes whose session id is `sid` (the launcher's own session)."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        pid = int(entry)
        try:
            text = Path(f"/proc/{pid}/stat").read_text()
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue
        fields = text[text.rindex(")") + 2 :].split()
        # fields[0] = state, [1] = ppid, [2] = pgrp, [3] = session
        if int(fields[3]) == sid and fields[0] not in ("Z", "X"):
            found.append(pid)
    return found


def read_pids(run_dir: Path) -> dict[str, int]:
    """RUN_DIR/pids as {node: pid} (empty when the file is not there yet)."""
    path = Path(run_dir) / "pids"
    out: dict[str, int] = {}
    if not path.exists():
        return out
    for line in path.read_text().splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit():
            out[parts[0]] = int(parts[1])
    return out


def wait_until(predicate, timeout_s: float = HANG_S, interval_s: float = 0.05) -> bool:
    """Polls `predicate` until it is true or `timeout_s` passed; returns its last value."""
    deadline = time.monotonic() + timeout_s
    while True:
        if predicate():
            return True
        if time.monotonic() >= deadline:
            return bool(predicate())
        time.sleep(interval_s)


class ProcessHandle:
    """One running process, held by a pidfd (os.pidfd_open): a signal sent through it can
    never reach another process that got the pid after this one exited, and it tells
    whether the process has exited (a pidfd is readable from then on, reaped or not)."""

    def __init__(self, name: str, pid: int):
        self.name, self.pid = name, pid
        self.fd = os.pidfd_open(pid)
        # The pid could have been reused between reading it and opening the pidfd: the
        # process the fd holds must be the node's binary, and running.
        try:
            exe = os.readlink(f"/proc/{pid}/exe")
        except OSError:
            exe = ""
        if Path(exe).name != name or self.exited():
            os.close(self.fd)
            raise ProcessLookupError(f"{name} (pid {pid}) is not running (pid {pid} is {exe or 'gone'})")

    def exited(self) -> bool:
        """True once the process has ended (a zombie or reaped)."""
        import select

        return bool(select.select([self.fd], [], [], 0)[0])

    def signal(self, sig: int) -> bool:
        """Sends `sig`; False when the process is gone (reaped). A zombie takes a signal
        without effect: ask exited()."""
        try:
            signal.pidfd_send_signal(self.fd, sig)
            return True
        except ProcessLookupError:
            return False

    def close(self) -> None:
        os.close(self.fd)


class Launch:
    """One run of sim.sh, with its stdout and stderr captured to files of the run dir's
    parent (so that the run dir holds only what the launcher writes)."""

    def __init__(self, args: list[str], run_dir: Path, domain: int, env: dict[str, str]):
        self.args = list(args)
        self.run_dir = Path(run_dir)
        self.domain = domain
        self.run_dir.parent.mkdir(parents=True, exist_ok=True)
        self.stdout_path = self.run_dir.parent / f"{self.run_dir.name}.stdout"
        self.stderr_path = self.run_dir.parent / f"{self.run_dir.name}.stderr"
        self._stdout = open(self.stdout_path, "wb")
        self._stderr = open(self.stderr_path, "wb")
        cmd = [str(LAUNCHER), *self.args, "--domain-id", str(domain), "--run-dir", str(self.run_dir)]
        self.cmd = cmd
        self.started = time.monotonic()
        self.popen = subprocess.Popen(
            cmd,
            cwd=str(ROOT),
            env=env,
            stdin=subprocess.DEVNULL,
            stdout=self._stdout,
            stderr=self._stderr,
            start_new_session=True,
        )
        self.pid = self.popen.pid
        # Every node pid ever seen in RUN_DIR/pids (the file could be rewritten).
        self.known_pids: dict[str, int] = {}

    # -- observation -------------------------------------------------------------------
    def pids(self) -> dict[str, int]:
        p = read_pids(self.run_dir)
        self.known_pids.update(p)
        return p

    def stdout(self) -> str:
        self._stdout.flush()
        return self.stdout_path.read_text(errors="replace")

    def stderr(self) -> str:
        self._stderr.flush()
        return self.stderr_path.read_text(errors="replace")

    def log(self, node: str) -> str:
        path = self.run_dir / f"{node}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    def wait_graph_matched(self) -> bool:
        """Waits until the plant logs that the graph's nodes found each other: every node
        and its endpoints exist then. A ROS 2 tool that starts its participant at the same
        moment as the nodes was seen to miss some of their node names and services for
        good (README, "Known limitations"); probes of the graph's names join after this.
        False when the launcher ended first (the nodes' start timeout ran out)."""
        return self.wait_for(lambda: "graph matched" in self.log("quarter_car")) and self.popen.poll() is None

    def wait_for(self, predicate, timeout_s: float = HANG_S, interval_s: float = 0.05) -> bool:
        """Waits until `predicate()` is true or the launcher has exited (the run ended, or
        the graph's own timeouts stopped it), whichever comes first; returns
        `predicate()`. `timeout_s` only ends a hung run (HANG_S)."""
        wait_until(lambda: predicate() or self.popen.poll() is not None, timeout_s, interval_s)
        return bool(predicate())

    def wait(self, timeout_s: float = HANG_S) -> int | None:
        """The launcher's exit status, or None if it still runs after `timeout_s` (HANG_S
        by default: a hung run; a run's own timeouts end it long before)."""
        try:
            return self.popen.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def timed_out(self) -> dict[str, str]:
        """{node: line} of the nodes whose log says that one of their own waits ran out."""
        found = {}
        for path in sorted(self.run_dir.glob("*.log")):
            for line in path.read_text(errors="replace").splitlines():
                if TIMED_OUT.search(line):
                    found[path.stem] = line
                    break
        return found

    def diagnostics(self) -> str:
        """Everything useful when an assertion fails: command, exit, outputs, node logs."""
        parts = [f"command: {' '.join(self.cmd)}", f"exit: {self.popen.poll()}",
                 f"--- stdout ---\n{self.stdout()[-3000:]}", f"--- stderr ---\n{self.stderr()[-3000:]}"]
        for node in NODES:
            text = self.log(node)
            if text:
                parts.append(f"--- {node}.log ---\n{text[-2000:]}")
        return "\n".join(parts)

    # -- teardown ----------------------------------------------------------------------
    def stop(self) -> list[str]:
        """Terminates the launcher, then kills whatever it started and is still alive.
        Returns a description of every process still alive afterwards (empty when all
        are gone)."""
        self.pids()
        if self.popen.poll() is None:
            try:
                self.popen.terminate()
            except ProcessLookupError:
                pass
            if self.wait(6.0) is None:
                try:
                    self.popen.kill()
                except ProcessLookupError:
                    pass
                self.wait(5.0)
        self.pids()
        victims = dict(self.known_pids)
        for pid in session_members(self.pid):
            if pid != self.pid:
                victims.setdefault(f"session-member-{pid}", pid)
        for name, pid in victims.items():
            if is_alive(pid):
                try:
                    os.kill(pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
        wait_until(lambda: not any(is_alive(p) for p in victims.values()), 5.0)
        self._stdout.close()
        self._stderr.close()
        left = [f"{name} (pid {pid})" for name, pid in victims.items() if is_alive(pid)]
        if self.popen.poll() is None:
            left.append(f"launcher (pid {self.pid})")
        left += [f"session member pid {p}" for p in session_members(self.pid)]
        return left
