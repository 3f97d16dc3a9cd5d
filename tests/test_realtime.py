"""Real-time mode: wall-clock timers, the loop latency measured by the plant."""

from __future__ import annotations

import json
import re


def test_realtime(launch):
    run = launch(["--mode", "realtime", "--duration-s", "3"])
    rc = run.wait(60.0)
    out = run.stdout()
    print(out)
    assert rc == 0, run.diagnostics()
    for label in ("comfort", "road holding", "travel", "drive power"):
        assert re.search(rf"^{label}\s.*\d", out, re.M), f"no {label} line in:\n{out}"
    assert "realtime" in out
    assert re.search(r"^loop latency.*median_s", out, re.M), f"no loop latency line in:\n{out}"
    lat = json.loads((run.run_dir / "latency.json").read_text())
    print("latency.json:", lat)
    assert 0.0 < lat["median_s"] <= lat["p99_s"] < 0.1, lat


def test_realtime_no_spurious_mismatch_warning(launch):
    """MRD with the fuzzy controller: every command is a current, so the damper has no
    reason to warn that a command's kind does not fit it."""
    run = launch(["--mode", "realtime", "--duration-s", "3", "--damper", "mrd",
                  "--controller", "fuzzy"])
    rc = run.wait(60.0)
    assert rc == 0, run.diagnostics()
    log = run.log("damper")
    assert "does not fit this damper" not in log, log
