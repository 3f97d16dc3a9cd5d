#!/usr/bin/env python3
"""The CPU time of every process of a graph run: polls RUN_DIR/pids and /proc/PID/stat
until the launcher (LAUNCHER_PID) exits, keeping each process's last user + system time.
Usage: scripts/cpu-of-run.py RUN_DIR LAUNCHER_PID STEPS OUT_JSON"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

TICK = os.sysconf("SC_CLK_TCK")


def cpu_s(pid: int) -> float | None:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None
    return (int(fields[11]) + int(fields[12])) / TICK  # utime, stime


def main() -> None:
    run, launcher, steps, out = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), Path(sys.argv[4])
    last: dict[str, float] = {}
    while Path(f"/proc/{launcher}").exists():
        pids = run / "pids"
        if pids.exists():
            for line in pids.read_text().splitlines():
                parts = line.split()
                if len(parts) == 2 and parts[1].isdigit():
                    v = cpu_s(int(parts[1]))
                    if v is not None:
                        last[parts[0]] = v
        time.sleep(0.1)
    out.write_text(json.dumps({"steps": steps, "cpu_s": last}, indent=1))


if __name__ == "__main__":
    main()
