"""scripts/multihost.sh, the graph split over two network namespaces (two "hosts" joined
by a veth pair), where this machine allows `ip netns` (root): the lockstep run across the
link is bit-identical to simulate, and the real-time run reports a loop latency."""

from __future__ import annotations

import os
import re
import shutil
import subprocess

import pytest

from helpers.procs import ROOT


def netns_allowed() -> str | None:
    """None when a network namespace can be made here, else why not."""
    if os.geteuid() != 0:
        return "not root"
    if shutil.which("ip") is None:
        return "no ip (iproute2)"
    name = f"dbw-probe-{os.getpid()}"
    made = subprocess.run(["ip", "netns", "add", name], capture_output=True, text=True)
    if made.returncode != 0:
        return f"ip netns add refused: {made.stderr.strip()}"
    subprocess.run(["ip", "netns", "del", name], capture_output=True)
    return None


def test_the_graph_split_over_two_namespaces_is_bit_identical(tmp_path):
    why = netns_allowed()
    if why is not None:
        pytest.skip(f"scripts/multihost.sh needs network namespaces: {why}")
    before = set(subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split())
    done = subprocess.run([str(ROOT / "scripts" / "multihost.sh"), "--duration-s", "4", "--out", str(tmp_path)],
                          cwd=str(ROOT), capture_output=True, text=True, timeout=600, stdin=subprocess.DEVNULL)
    print(done.stdout, done.stderr)
    assert done.returncode == 0, done.stderr
    rows = [line for line in done.stdout.splitlines() if line.startswith(("no delay", "1 ms"))]
    assert rows and rows[0].startswith("no delay"), done.stdout
    for row in rows:
        assert "bit-identical" in row, row
        assert re.search(r"\d+ steps/s", row), row
        assert re.search(r"\d+\.\d+ ms, \d+\.\d+ ms \(\d+ samples", row), row
    # The namespaces are gone again.
    after = set(subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split())
    assert not {n for n in after - before if n.startswith("dbw-")}, after
