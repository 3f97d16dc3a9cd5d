"""README.md is tested: every command in its ```sh blocks runs here, as a user would type
it, so that a command that stops working fails CI.

Each block runs as one bash script (`set -euo pipefail`, so its variables such as `B=` and
the files one command leaves for the next carry over), the blocks in README order, in a
scratch directory that links the repository's own directories (target/, params/,
launch-scripts/, ...) but not build/ or report/: whatever a command writes lands in the
scratch directory, never in the source tree.

A few commands are changed before they run, each by a rule below that says why (mostly:
shorter runs), and two are not run here (the setup, which CI runs before this suite, and
the test command, which is this suite). Every rule and every skip must still match a line
of README, so that neither list can outlive the README it describes.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
from pathlib import Path

import pytest

from helpers.procs import HANG_S, ROOT, is_alive, session_members, wait_until

README = ROOT / "README.md"

# Linked into the scratch directory (build/ and report/ are not: outputs go there fresh).
LINKED = ("target", "params", "launch-scripts", "scripts", "msgs", "data", "layouts", "crates",
          "nodes", "docs", "Cargo.toml", "Cargo.lock", ".venv")

# (pattern, replacement, why): applied in order to every command line.
RULES: list[tuple[str, str, str]] = [
    (r"^(launch-scripts/sim\.sh\b.*?) --duration-s \d+(\.\d+)?", r"\1 --duration-s 4",
     "graph runs of 4 s, one past the settling time (a minute of lockstep is half a minute here)"),
    (r"^launch-scripts/sim\.sh(?!.*--duration-s)", "launch-scripts/sim.sh --duration-s 4",
     "the same for the graph runs that take params' 60 s"),
    (r"--domain-id 42\b", "--domain-id $ROS_DOMAIN_ID",
     "this test's own ROS_DOMAIN_ID (every test has its own; README's 42 is an example)"),
    (r"^(\$B|target/debug/damp-by-wire) (report|table2)\b(.*?)( --seeds \d+)?( --out \S+)",
     r"\1 \2\3\5 --seeds 1 --train-seeds 1 --train-duration-s 4 --duration-s 4",
     "Table 2 on one seed of 4 s per cell (the full report takes minutes)"),
    (r"diagnose-benchmark --runs 100 --seed 1000", "diagnose-benchmark --runs 1 --seed 1000",
     "one benchmark run, not a hundred (the figures in README are the hundred's)"),
    (r"^(\$B diagnose-bench --model mrd) (--out)", r"\1 --effects seal_friction \2",
     "one candidate effect of the MRD's bench library, not all seven (80 s)"),
    (r"^(\$B diagnose-bench --model fd)\b(?!.*--effects)", r"\1 --effects seal_friction",
     "one candidate effect of the FD's bench library, not all of them"),
    (r"^(\$B make-measured .*)--duration-s 60\b", r"\1--duration-s 30",
     "a 30 s measured bag: its diagnosis takes half as long"),
]

# Commands not run by this test, and why.
SKIPS: dict[str, str] = {
    "scripts/setup.sh": "the setup: CI runs it (.ci/run) before this suite, on a clean clone",
    "scripts/test.sh": "the test command: this suite is its last stage",
    "sudo scripts/multihost.sh": "needs root and network namespaces: tests/test_multihost.py "
                                 "runs it where `ip netns` is allowed",
}

# A block that runs longer is hung (a guard, not a verdict: blocks take seconds to a few
# minutes, longer on a loaded machine).
BLOCK_TIMEOUT_S = HANG_S


def snapshot(directory: Path) -> dict[str, tuple[int, int]]:
    """Every file under `directory` with its size and modification time [ns]."""
    return {str(p.relative_to(directory)): (p.stat().st_size, p.stat().st_mtime_ns)
            for p in sorted(directory.rglob("*")) if p.is_file()}


def sh_blocks(text: str) -> list[tuple[int, list[str]]]:
    """The ```sh blocks of `text`: (line number of the fence, the block's lines)."""
    blocks, lines = [], text.splitlines()
    k = 0
    while k < len(lines):
        if lines[k].strip() == "```sh":
            start, body = k + 1, []
            k += 1
            while k < len(lines) and lines[k].strip() != "```":
                body.append(lines[k])
                k += 1
            blocks.append((start, body))
        k += 1
    return blocks


def rewrite(line: str, used: set[int]) -> str:
    """`line` with the rules applied (the ones that changed it added to `used`)."""
    # The rules see the command without its trailing comment.
    command, comment = line, ""
    m = re.match(r"^(.*?)(\s+#\s.*)$", line)
    if m and "'" not in m.group(2):
        command, comment = m.group(1), m.group(2)
    for i, (pattern, replacement, _) in enumerate(RULES):
        new = re.sub(pattern, replacement, command)
        if new != command:
            used.add(i)
            command = new
    return command + comment


def script_of(body: list[str], used_rules: set[int], used_skips: set[str]) -> str:
    out = ["set -euo pipefail"]
    for line in body:
        bare = line.split("#", 1)[0].strip()
        if bare in SKIPS:
            used_skips.add(bare)
            out.append(f"# skipped: {line}  ({SKIPS[bare]})")
            continue
        out.append(rewrite(line, used_rules))
    return "\n".join(out) + "\n"


BLOCKS = sh_blocks(README.read_text())


def test_readme_has_command_blocks_and_every_rule_and_skip_matches():
    assert len(BLOCKS) >= 6, BLOCKS
    used_rules: set[int] = set()
    used_skips: set[str] = set()
    for _, body in BLOCKS:
        script_of(body, used_rules, used_skips)
    unused = [RULES[i][2] for i in range(len(RULES)) if i not in used_rules]
    assert not unused, f"rules that match no README line (README changed?): {unused}"
    assert used_skips == set(SKIPS), f"skips that match no README line: {set(SKIPS) - used_skips}"
    # A rule that rewrites a line to something no longer runnable would show in the blocks'
    # runs; here: no synopsis syntax left outside comments.
    for _, body in BLOCKS:
        for line in body:
            command = line.split(" # ", 1)[0]
            assert not re.search(r"\[--|\bDIR\b|\bFILE\b", command), f"not a command: {line}"


def test_the_rule_machinery_rewrites_and_keeps_comments():
    used: set[int] = set()
    line = "launch-scripts/sim.sh --mode realtime --duration-s 10          # wall-clock timers"
    assert rewrite(line, used) == "launch-scripts/sim.sh --mode realtime --duration-s 4          # wall-clock timers"
    assert used == {0}
    assert rewrite("launch-scripts/sim.sh --without controller & graph=$!", set()) == \
        "launch-scripts/sim.sh --duration-s 4 --without controller & graph=$!"
    assert rewrite("echo untouched", set()) == "echo untouched"


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    work = tmp_path_factory.mktemp("readme")
    for name in LINKED:
        if (ROOT / name).exists():
            (work / name).symlink_to(ROOT / name)
    return work


@pytest.mark.parametrize("start,body", BLOCKS, ids=[f"README-line-{s}" for s, _ in BLOCKS])
def test_readme_block_runs(start, body, scratch, ros_env, domain):
    script = script_of(body, set(), set())
    before = snapshot(ROOT / "report")
    path = scratch / f"block-{start}.sh"
    path.write_text(script)
    out_path, err_path = scratch / f"block-{start}.stdout", scratch / f"block-{start}.stderr"
    env = dict(ros_env, ROS_DOMAIN_ID=str(domain))
    with open(out_path, "wb") as out, open(err_path, "wb") as err:
        proc = subprocess.Popen(["bash", str(path)], cwd=str(scratch), env=env,
                                stdin=subprocess.DEVNULL, stdout=out, stderr=err,
                                start_new_session=True)
        try:
            rc = proc.wait(timeout=BLOCK_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            rc = None
        finally:
            # The script's session holds every process it started (launchers, nodes):
            # each is killed by its own pid, and none may survive.
            members = [p for p in session_members(proc.pid)]
            for pid in [proc.pid, *members]:
                if is_alive(pid):
                    try:
                        os.kill(pid, signal.SIGKILL)
                    except ProcessLookupError:
                        pass
            wait_until(lambda: not any(is_alive(p) for p in [proc.pid, *members]), 5.0)
            proc.wait(timeout=5)
    stdout, stderr = out_path.read_text(errors="replace"), err_path.read_text(errors="replace")
    after = snapshot(ROOT / "report")
    print(f"--- README line {start}\n{script}--- stdout\n{stdout[-3000:]}\n--- stderr\n{stderr[-3000:]}")
    assert rc == 0, f"README block at line {start} exited {rc}:\n{script}\n{stderr[-3000:]}"
    assert not session_members(proc.pid), "processes of the block survived"
    # The committed report/ is not touched (the block's `report --out report` writes the
    # scratch directory's).
    assert after == before, "a README command changed the source tree's report/"
