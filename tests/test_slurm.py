"""scripts/slurm/ on a real Slurm cluster of one node started here: the distribution's
slurm-wlm and munge (installed with apt-get if missing), a munged with its own key and
socket, slurmctld and slurmd with a slurm.conf of the test's own, all under tmp_path and in
a network namespace of their own (slurmctld binds every address of its host, whatever
slurm.conf says: in the namespace that is only its loopback, so nothing is reachable from
off the machine and nothing leaves it).

What it proves: submit-study.sh counts the list's bags as diagnose-many does (the list has
comments, an indented comment, blank and whitespace-only lines, a CRLF line and no final
newline), submits a job array of exactly that many tasks and a reduction that runs after
the array; every task runs diagnose-array.sbatch to a result file and exits 0, the
reduction (reduce.sbatch) completes, and the study JSON it writes is byte for byte what the
in-process `diagnose-many --list LIST --json` with the same model flags prints, naming the
hidden effect (mount_compliance) on all six bags with nothing failed. reduce.sbatch, given
a results directory where one task's file is missing, names that task and exits 3. Then
submit-array.sh runs a 3-run diagnose-benchmark as an array of one task per run and a
short Table 2 as one of a task per cell, each with its reduction after it: every task
completes with its result file, and each reduced JSON equals the in-process run's in
everything but the wall times.

Skipped only when apt-get cannot install slurm-wlm and munge (the reason is apt's error).
Every daemon is ended by its own pid (SIGTERM, then SIGKILL), also on failure, then every
process left in the namespace (job steps) by its pid; the test fails if one survives.
"""

from __future__ import annotations

import difflib
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import pytest

from helpers.procs import BIN_DIR, HANG_S, ROOT, is_alive, wait_until

CLI = BIN_DIR / "damp-by-wire"
SCRIPTS = ROOT / "scripts" / "slurm"
PACKAGES = ("slurm-wlm", "munge")
# The programs the test runs from those packages.
PROGRAMS = ("munged", "mungekey", "slurmctld", "slurmd", "sbatch", "sinfo", "scontrol")
HIDDEN = "mount_compliance:stiffness_n_per_m=2e5"
MODEL_FLAGS = ["--effects", "mount_compliance,coil_lag,payload"]
SEEDS = range(1, 7)
BENCH_RUNS = 3
BENCH_FLAGS = ["--runs", str(BENCH_RUNS), "--seed", "7", "--duration-s", "10"]
TABLE2_FLAGS = ["--seeds", "1", "--train-seeds", "1", "--train-duration-s", "4", "--duration-s", "4"]
# How long a daemon gets to exit on SIGTERM before SIGKILL [s].
GRACE_S = 10.0
TERMINAL = {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY",
            "BOOT_FAIL", "DEADLINE", "PREEMPTED"}


# -- the packages --------------------------------------------------------------------------
def _installed(pkg: str) -> bool:
    q = subprocess.run(["dpkg-query", "-W", "-f=${Status}", pkg], capture_output=True, text=True)
    return q.returncode == 0 and q.stdout.strip() == "install ok installed"


def _apt_error(done: subprocess.CompletedProcess) -> str:
    text = (done.stderr or "").strip() or (done.stdout or "").strip()
    return " | ".join(text.splitlines()[-6:]) or f"exit {done.returncode}"


def ensure_packages() -> None:
    """slurm-wlm and munge installed (apt-get install if not), or the test skipped with
    apt's error. The packages' services are not started: a policy-rc.d saying so is put
    in place for the install when the machine has none (and removed afterwards)."""
    if all(_installed(p) for p in PACKAGES) and all(shutil.which(p) for p in PROGRAMS):
        return
    if os.geteuid() != 0 or shutil.which("apt-get") is None:
        pytest.skip(f"{' and '.join(PACKAGES)} are not installed and apt-get cannot install them "
                    f"({'not root' if os.geteuid() != 0 else 'no apt-get'})")
    env = dict(os.environ, DEBIAN_FRONTEND="noninteractive")
    try:
        policy = subprocess.run(["apt-cache", "policy", "slurm-wlm"], capture_output=True, text=True,
                                env=env, timeout=HANG_S)
        if not re.search(r"Candidate: (?!\(none\))\S", policy.stdout):
            update = subprocess.run(["apt-get", "update"], capture_output=True, text=True, env=env,
                                    timeout=HANG_S, stdin=subprocess.DEVNULL)
            if update.returncode != 0:
                pytest.skip(f"apt-get update failed: {_apt_error(update)}")
        policy_rc = Path("/usr/sbin/policy-rc.d")
        made_policy = not policy_rc.exists()
        if made_policy:
            policy_rc.write_text("#!/bin/sh\n# tests/test_slurm.py: no service starts during its install\nexit 101\n")
            policy_rc.chmod(0o755)
        try:
            install = subprocess.run(["apt-get", "install", "-y", "--no-install-recommends", *PACKAGES],
                                     capture_output=True, text=True, env=env, timeout=HANG_S,
                                     stdin=subprocess.DEVNULL)
        finally:
            if made_policy:
                policy_rc.unlink()
    except subprocess.TimeoutExpired as e:
        pytest.skip(f"apt-get did not finish within {HANG_S:.0f} s: {e.cmd}")
    if install.returncode != 0:
        pytest.skip(f"apt-get install {' '.join(PACKAGES)} failed: {_apt_error(install)}")
    missing = [p for p in PROGRAMS if shutil.which(p) is None]
    assert not missing, f"installed {PACKAGES}, but {missing} are not on PATH"


# -- the cluster ---------------------------------------------------------------------------
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Namespace:
    """A network namespace with only its loopback, up."""

    def __init__(self, name: str):
        self.name = name
        made = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True)
        assert made.returncode == 0, (
            f"ip netns add {name} failed: {made.stderr.strip()}: the test runs Slurm in a network "
            "namespace of its own (slurmctld binds every address of its host)")
        self.path = Path("/run/netns") / name
        # 127.0.0.2 beside 127.0.0.1: glibc's getaddrinfo with AI_ADDRCONFIG (Slurm's) finds
        # no IPv4 address where 127.0.0.1 is the only one and resolves nothing, not even
        # "127.0.0.1". Both are loopback addresses.
        for args in (["link", "set", "lo", "up"], ["addr", "add", "127.0.0.2/8", "dev", "lo"]):
            done = subprocess.run(["ip", "-n", name, *args], capture_output=True, text=True)
            if done.returncode != 0:
                self.delete()
            assert done.returncode == 0, f"ip -n {name} {' '.join(args)}: {done.stderr}"

    def cmd(self, *args: str) -> list[str]:
        """`args` run inside the namespace. nsenter execs them (the same pid) and, unlike
        `ip netns exec`, leaves /sys as it is (slurmd needs the host's /sys/fs/cgroup)."""
        return ["nsenter", f"--net={self.path}", *args]

    def pids(self) -> list[int]:
        """Live processes inside the namespace (their /proc/PID/ns/net is this one)."""
        ns = os.stat(self.path)
        found = []
        for entry in os.listdir("/proc"):
            if not entry.isdigit():
                continue
            try:
                st = os.stat(f"/proc/{entry}/ns/net")
            except OSError:
                continue
            if (st.st_dev, st.st_ino) == (ns.st_dev, ns.st_ino) and is_alive(int(entry)):
                found.append(int(entry))
        return found

    def delete(self) -> None:
        subprocess.run(["ip", "netns", "del", self.name], capture_output=True)


class Daemon:
    """One daemon in the foreground, a child of the test in a session of its own, its
    output in tmp_path/NAME.out."""

    def __init__(self, name: str, cmd: list[str], env: dict[str, str], logs: Path):
        self.name = name
        self.out_path = logs / f"{name}.out"
        self._out = open(self.out_path, "wb")
        self.popen = subprocess.Popen(cmd, env=env, stdin=subprocess.DEVNULL, stdout=self._out,
                                      stderr=subprocess.STDOUT, start_new_session=True)
        self.pid = self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def output(self) -> str:
        self._out.flush()
        return self.out_path.read_text(errors="replace")

    def stop(self) -> None:
        """SIGTERM, then SIGKILL after GRACE_S; reaped (a child: its pid cannot have been
        reused before that)."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout=GRACE_S)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(timeout=GRACE_S)
        self._out.close()


def slurm_conf(tmp: Path, host: str, munge_socket: Path) -> str:
    d = {k: tmp / k for k in ("state", "spool", "log", "run")}
    for p in d.values():
        p.mkdir()
    return f"""# tests/test_slurm.py: one node, everything on 127.0.0.1 and under {tmp}
ClusterName=dbwtest
SlurmctldHost={host}(127.0.0.1)
SlurmctldPort={free_port()}
SlurmdPort={free_port()}
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket={munge_socket}
CommunicationParameters=NoInAddrAny
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
MinJobAge=3600
MailProg=/bin/true
StateSaveLocation={d['state']}
SlurmdSpoolDir={d['spool']}
SlurmctldPidFile={d['run']}/slurmctld.pid
SlurmdPidFile={d['run']}/slurmd.pid
SlurmctldLogFile={d['log']}/slurmctld.log
SlurmdLogFile={d['log']}/slurmd.log
SlurmctldDebug=info
SlurmdDebug=info
NodeName={host} NodeAddr=127.0.0.1 CPUs={os.cpu_count() or 1} RealMemory=1000 State=UNKNOWN
PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP
"""


def job_records(ns: Namespace, env: dict[str, str], job: str) -> list[dict[str, str]]:
    """`scontrol -o show job JOB` as one {key: value} per record (per array task)."""
    done = subprocess.run(ns.cmd("scontrol", "-o", "show", "job", job), env=env, capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, f"scontrol show job {job}: {done.stderr}"
    return [dict(re.findall(r"(\w+)=(\S*)", line)) for line in done.stdout.splitlines() if line.strip()]


def make_bags(bags: Path) -> None:
    """Six 30 s bags with the same hidden effect, two at a time."""
    bags.mkdir()
    pending = list(SEEDS)
    while pending:
        running = []
        for seed in pending[:2]:
            cmd = [str(CLI), "make-measured", "--effect", HIDDEN, "--duration-s", "30", "--seed", str(seed),
                   "--out", str(bags / f"bag{seed}")]
            running.append((cmd, subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                                  stderr=subprocess.PIPE, text=True)))
        for cmd, p in running:
            out, err = p.communicate(timeout=HANG_S)
            assert p.returncode == 0, f"{cmd}: exit {p.returncode}\n{out[-2000:]}\n{err[-2000:]}"
        pending = pending[2:]


def write_list(path: Path) -> None:
    """The six bags, with every kind of line the CLI does not count as a bag."""
    path.write_bytes(
        b"# six bags, one hidden effect; path then metadata\n"
        b"bag1 seed=1\n"
        b"\n"
        b"bag2 seed=2\n"
        b"   # an indented comment\n"
        b"bag3 seed=3\r\n"
        b" \t \n"
        b"  bag4 seed=4\n"
        b"#bag-not-in-the-study seed=0\n"
        b"bag5 seed=5\t\n"
        b"bag6 seed=6"  # no final newline
    )


def without_wall_times(command: str, result: dict) -> dict:
    """A diagnose-benchmark or table2 --json without its wall times, the one thing no two
    machines (or an array's tasks against one process) share."""
    if command == "table2":
        del result["wall_s"]
        return result
    for key in ("wall_s", "median_wall_s"):
        del result["scores"][key]
    for r in result["runs"]:
        del r["wall_s"]
    return result


def submit_and_wait(ns, env, tmp_path: Path, script: str, args: list[str], all_up, diagnostics) -> dict[str, str]:
    """Runs scripts/slurm/SCRIPT ARGS (a submit script: it prints array_job=ID and
    reduce_job=ID) and waits until the reduction job has ended; returns the two ids."""
    submit = subprocess.run(
        ns.cmd(str(SCRIPTS / script), *args),
        env=env, cwd=str(tmp_path), capture_output=True, text=True, timeout=HANG_S, stdin=subprocess.DEVNULL)
    assert submit.returncode == 0, f"{script}: exit {submit.returncode}\n{submit.stdout}\n{submit.stderr}"
    ids = dict(re.findall(r"^(array_job|reduce_job)=(\d+)$", submit.stdout, re.M))
    assert set(ids) == {"array_job", "reduce_job"}, submit.stdout
    print(submit.stderr.strip())

    def state() -> str:
        all_up()
        recs = job_records(ns, env, ids["reduce_job"])
        return recs[0].get("JobState", "") if recs else ""

    assert wait_until(lambda: state() in TERMINAL, HANG_S, 0.5), \
        f"{script}'s reduction job is {state()} after {HANG_S:.0f} s\n{diagnostics()}"
    return ids


def submit_array_and_compare(ns, env, tmp_path: Path, command: str, flags: list[str], files: list[str],
                             all_up, diagnostics) -> float:
    """submit-array.sh COMMAND: every task completes with its result file, the reduction
    completes, and its JSON equals the in-process run's but for the wall times. Returns the
    seconds from submission to the reduction's end."""
    results, out = tmp_path / f"{command}-results", tmp_path / f"{command}.json"
    t = time.monotonic()
    ids = submit_and_wait(ns, env, tmp_path, "submit-array.sh", [command, str(results), str(out), *flags],
                          all_up, diagnostics)
    elapsed = time.monotonic() - t
    logs = "\n".join(f"--- {f.name} ---\n{f.read_text(errors='replace')[-1500:]}"
                     for f in sorted((results / "logs").glob("*.out")))
    reduction = job_records(ns, env, ids["reduce_job"])[0]
    assert (reduction["JobState"], reduction["ExitCode"]) == ("COMPLETED", "0:0"), f"{reduction}\n{logs}"
    tasks = {int(r["ArrayTaskId"]): (r["JobState"], r["ExitCode"]) for r in job_records(ns, env, ids["array_job"])}
    assert tasks == {i: ("COMPLETED", "0:0") for i in range(len(files))}, f"{tasks}\n{logs}"
    assert sorted(p.name for p in results.glob("*.json")) == files, sorted(results.iterdir())
    in_process = subprocess.run([str(CLI), command, *flags, "--threads", "1", "--json"],
                                capture_output=True, timeout=HANG_S, stdin=subprocess.DEVNULL)
    assert in_process.returncode == 0, in_process.stderr.decode(errors="replace")
    assert without_wall_times(command, json.loads(out.read_text())) == \
        without_wall_times(command, json.loads(in_process.stdout)), \
        f"{command} reduced on Slurm differs from the in-process run"
    assert out.with_suffix(".txt").read_text().strip(), f"no table beside {out}"
    return elapsed


def first_difference(a: str, b: str) -> str:
    """Where two JSON texts differ: a unified diff of their indented forms (or of the raw
    texts when one does not parse)."""
    raw = (a, b)
    try:
        a, b = (json.dumps(json.loads(x), indent=1, sort_keys=False) for x in raw)
    except ValueError:
        pass
    diff = list(difflib.unified_diff(a.splitlines(), b.splitlines(), "reduced by Slurm", "in process",
                                     lineterm="", n=2))
    if not diff:
        at = next((i for i, (x, y) in enumerate(zip(*raw)) if x != y), min(map(len, raw)))
        return (f"the same JSON value, other bytes ({len(raw[0])} and {len(raw[1])} characters), first "
                f"differing at {at}: {raw[0][max(0, at - 40):at + 40]!r} vs {raw[1][max(0, at - 40):at + 40]!r}")
    return "\n".join(diff[:80])


def test_slurm_array_study(tmp_path):
    t_packages = time.monotonic()
    ensure_packages()
    t0 = time.monotonic()
    t_packages = t0 - t_packages
    host = subprocess.run(["hostname", "-s"], capture_output=True, text=True, check=True).stdout.strip()
    assert host, "hostname -s printed nothing"

    # munge: a key, socket, pid, log and seed of the test's own.
    key_dir = tmp_path / "munge"
    key_dir.mkdir(mode=0o700)
    sock_dir = tmp_path / "munge-socket"
    sock_dir.mkdir()
    os.chmod(sock_dir, 0o755)
    key = key_dir / "munge.key"
    made = subprocess.run(["mungekey", "--create", f"--keyfile={key}"], capture_output=True, text=True)
    assert made.returncode == 0, f"mungekey: {made.stderr}"
    munge_socket = sock_dir / "munge.socket"
    assert len(str(munge_socket)) < 100, f"{munge_socket}: too long for a unix socket"

    conf = tmp_path / "slurm.conf"
    conf.write_text(slurm_conf(tmp_path, host, munge_socket))
    # Nothing of a caller's Slurm job or of the scripts' inputs leaks in.
    scripts_inputs = {"LIST", "RESULTS", "OUT", "STUDY_JSON", "EXPECTED", "LOGS", "MODEL_FLAGS",
                      "DBW_SBATCH_ARGS", "ARRAY_MAX_RUNNING"}
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("SLURM_", "SBATCH_", "SALLOC_", "SRUN_")) and k not in scripts_inputs}
    env.update(SLURM_CONF=str(conf), DBW_BIN=str(CLI))
    logs = tmp_path / "daemons"
    logs.mkdir()

    ns = Namespace(f"dbw-slurm-{os.getpid()}")
    daemons: list[Daemon] = []
    left: list[str] = []
    try:
        def start(name: str, *cmd: str) -> Daemon:
            d = Daemon(name, ns.cmd(*cmd), env, logs)
            daemons.append(d)
            return d

        def diagnostics() -> str:
            parts = [f"--- {d.name} (pid {d.pid}, {'running' if d.alive() else f'exit {d.popen.poll()}'}) ---\n"
                     f"{d.output()[-3000:]}" for d in daemons]
            for f in sorted((tmp_path / "log").glob("*.log")):
                parts.append(f"--- {f.name} ---\n{f.read_text(errors='replace')[-3000:]}")
            return "\n".join(parts)

        def all_up() -> None:
            dead = [d.name for d in daemons if not d.alive()]
            assert not dead, f"{dead} ended:\n{diagnostics()}"

        # --force: munged wants every directory above its socket executable by all, and
        # pytest makes tmp_path's parents 0700; only root (the daemons, the jobs) uses it.
        munged = start("munged", "munged", "--foreground", "--force", f"--key-file={key}", f"--socket={munge_socket}",
                       f"--pid-file={key_dir / 'munged.pid'}", f"--log-file={key_dir / 'munged.log'}",
                       f"--seed-file={key_dir / 'munged.seed'}")
        assert wait_until(lambda: munge_socket.exists() or not munged.alive(), HANG_S), diagnostics()
        all_up()
        start("slurmctld", "slurmctld", "-D", "-f", str(conf))
        start("slurmd", "slurmd", "-D", "-f", str(conf), "-N", host)

        def node_state() -> str:
            all_up()
            q = subprocess.run(ns.cmd("sinfo", "-h", "-N", "-o", "%t"), env=env, capture_output=True,
                               text=True, timeout=60)
            return q.stdout.strip() if q.returncode == 0 else ""

        assert wait_until(lambda: node_state() == "idle", HANG_S, 0.5), \
            f"the node is not idle: sinfo says {node_state()!r}\n{diagnostics()}"
        t_up = time.monotonic()

        bags = tmp_path / "bags"
        t_bags = time.monotonic()
        make_bags(bags)
        t_bags = time.monotonic() - t_bags
        listing = bags / "study.list"
        write_list(listing)
        results, out = tmp_path / "results", tmp_path / "study"
        study_json = tmp_path / "study.json"
        t_submit = time.monotonic()
        ids = submit_and_wait(ns, env, tmp_path, "submit-study.sh",
                              [str(listing), str(results), str(out), *MODEL_FLAGS], all_up, diagnostics)
        t_done = time.monotonic()

        reduce_logs = {f.name: f.read_text(errors="replace") for f in (results / "logs").glob("*.out")}
        said = "\n".join(f"--- {k} ---\n{v[-1500:]}" for k, v in sorted(reduce_logs.items()))
        reduction = job_records(ns, env, ids["reduce_job"])[0]
        assert (reduction["JobState"], reduction["ExitCode"]) == ("COMPLETED", "0:0"), f"{reduction}\n{said}"
        array = job_records(ns, env, ids["array_job"])
        tasks = {int(r["ArrayTaskId"]): (r["JobState"], r["ExitCode"]) for r in array}
        assert tasks == {i: ("COMPLETED", "0:0") for i in range(len(SEEDS))}, f"{tasks}\n{said}"
        # The reduction started once the last task had ended (scontrol's times, to the second).
        assert reduction["StartTime"] >= max(r["EndTime"] for r in array), (reduction, array)
        assert sorted(p.name for p in results.glob("*.json")) == \
            [f"{i:05d}-bag{s}.json" for i, s in enumerate(SEEDS)], sorted(results.iterdir())

        # The same study in process.
        t_in = time.monotonic()
        in_process = subprocess.run([str(CLI), "diagnose-many", "--list", str(listing), "--json", *MODEL_FLAGS],
                                    capture_output=True, timeout=HANG_S, stdin=subprocess.DEVNULL)
        t_in = time.monotonic() - t_in
        assert in_process.returncode == 0, in_process.stderr.decode(errors="replace")
        reduced = study_json.read_bytes()
        assert reduced == in_process.stdout, (
            "the study reduced on Slurm differs from the in-process one:\n"
            + first_difference(reduced.decode(errors="replace"), in_process.stdout.decode(errors="replace")))

        study = json.loads(reduced)
        names = [f"bag{s}" for s in SEEDS]
        assert [b["name"] for b in study["bags"]] == names, [b.get("name") for b in study["bags"]]
        assert study["failed"] == [], study["failed"]
        mount = [e for e in study["effects"] if e["effect"] == "mount_compliance"]
        assert mount, f"no mount_compliance in {[e['effect'] for e in study['effects']]}"
        assert mount[0]["bags"] == names and mount[0]["on_every_bag"] is True, mount[0]
        # The study directory holds the same study, indented.
        assert json.loads((out / "study.json").read_text()) == study

        # A task that wrote nothing is named by the reduction, which then exits 3.
        partial = tmp_path / "results-one-missing"
        partial.mkdir()
        for f in sorted(results.glob("*.json"))[:2] + sorted(results.glob("*.json"))[3:]:
            shutil.copy(f, partial / f.name)
        check = subprocess.run(["bash", str(SCRIPTS / "reduce.sbatch")], capture_output=True, text=True,
                               timeout=HANG_S, stdin=subprocess.DEVNULL,
                               env=dict(env, RESULTS=str(partial), OUT=str(tmp_path / "study-partial"),
                                        EXPECTED=str(len(SEEDS))))
        assert check.returncode == 3, f"exit {check.returncode}\n{check.stderr}"
        assert "1 of 6 tasks wrote no result (task ids: 2)" in check.stderr, check.stderr
        assert len(json.loads((tmp_path / "study-partial.json").read_text())["bags"]) == len(SEEDS) - 1

        # A benchmark (one array task per run) and Table 2 (one per cell) the same way.
        arrays = {}
        for command, flags, tasks in (("diagnose-benchmark", BENCH_FLAGS, [f"run-{i:05d}.json" for i in range(BENCH_RUNS)]),
                                      ("table2", TABLE2_FLAGS, [f"cell-{i:02d}.json" for i in range(12)])):
            arrays[command] = submit_array_and_compare(ns, env, tmp_path, command, flags, tasks, all_up, diagnostics)

        print(f"slurm: packages there in {t_packages:.1f} s, daemons up in {t_up - t0:.1f} s, "
              f"{len(SEEDS)} bags made in {t_bags:.1f} s; submitted to reduced {t_done - t_submit:.1f} s "
              f"for {len(SEEDS)} bags on {os.cpu_count()} CPUs; in process {t_in:.1f} s; "
              f"study byte-identical ({len(reduced)} bytes); submitted to reduced, equal to in process but "
              f"for wall times: a {BENCH_RUNS}-run benchmark in {arrays['diagnose-benchmark']:.1f} s, "
              f"Table 2 (12 cells, short runs) in {arrays['table2']:.1f} s")
    finally:
        for d in reversed(daemons):
            d.stop()
        # Job steps (slurmstepd, the jobs' processes) outlive slurmd: killed by their pids.
        strays = ns.pids()
        if strays:
            print(f"killing {len(strays)} processes left in the namespace: {strays}")
        for pid in strays:
            try:
                os.kill(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
        wait_until(lambda: not ns.pids(), GRACE_S)
        left = [f"{d.name} (pid {d.pid})" for d in daemons if is_alive(d.pid)]
        left += [f"pid {p} in the namespace" for p in ns.pids()]
        ns.delete()
    assert not left, f"processes still alive after teardown: {left}"
