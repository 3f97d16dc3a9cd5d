"""`sim.sh --help` lists every option the launcher takes (a user reads the help, not the
script): each `--flag)` label of its argument parser appears in the help text."""

from __future__ import annotations

import re
import subprocess

from helpers.procs import LAUNCHER


def test_help_lists_every_option():
    script = LAUNCHER.read_text()
    # The case labels of the argument loop: `    --damper) ...` or `    -h|--help) ...`.
    labels = set()
    for m in re.finditer(r"^\s+((?:-{1,2}[a-z-]+\|?)+)\)", script, re.M):
        labels.update(f for f in m.group(1).split("|") if f)
    assert {"--damper", "--discovery-range", "--record", "--help"} <= labels, labels
    out = subprocess.run([str(LAUNCHER), "--help"], capture_output=True, text=True, timeout=10,
                         stdin=subprocess.DEVNULL)
    assert out.returncode == 0, out.stderr
    missing = sorted(f for f in labels if not re.search(rf"(^|[\s,]){re.escape(f)}\b", out.stdout, re.M))
    assert not missing, f"options missing from --help: {missing}\n{out.stdout}"
