"""scripts/bench-many.sh, the throughput benchmark of diagnose-many, diagnose-benchmark and
table2, runs and keeps its promise on any machine: the study diagnosed one bag at a time
and one bag per core is the same, byte for byte, the benchmark and the table on one thread
and on one per core the same but for their wall times, and the rates are printed (how fast
is the benchmark's figure, never this test's verdict)."""

from __future__ import annotations

import json
import re
import subprocess

from helpers.procs import ROOT


def test_the_throughput_benchmark_prints_its_rates_and_both_studies_agree(tmp_path):
    out = tmp_path / "bench-many"
    done = subprocess.run(
        [str(ROOT / "scripts" / "bench-many.sh"), "--bags", "2", "--duration-s", "5", "--runs", "2", "--run-duration-s", "10",
         "--table2", "--out", str(out)],
        cwd=str(ROOT), stdin=subprocess.DEVNULL, capture_output=True, text=True, timeout=900)
    print(done.stdout, done.stderr)
    assert done.returncode == 0, done.stderr
    rates = re.search(r"1 thread ([0-9.]+) s \(([0-9.]+) bags/min\), (\d+) threads ([0-9.]+) s \(([0-9.]+) bags/min\)",
                      done.stdout)
    assert rates, done.stdout
    assert float(rates.group(2)) > 0 and float(rates.group(5)) > 0, done.stdout
    assert re.search(r"rate on \d+ threads / rate on 1: [0-9.]+ \(the studies byte-identical\)", done.stdout)
    one, many = (out / "study-1.json").read_bytes(), (out / f"study-{rates.group(3)}.json").read_bytes()
    assert one == many and b'"mount_compliance"' in one
    for what, unit in (("diagnose-benchmark, 2 runs of 10 s", "runs"), ("table2, 12 cells on short runs", "cells")):
        line = re.search(re.escape(what) + rf": 1 thread ([0-9.]+) s \(([0-9.]+) {unit}/min\), (\d+) threads ([0-9.]+) s "
                         rf"\(([0-9.]+) {unit}/min\)\nrate on \d+ threads / rate on 1: [0-9.]+ \(the results equal but for wall times\)",
                         done.stdout)
        assert line, (what, done.stdout)
        assert float(line.group(2)) > 0 and float(line.group(5)) > 0, done.stdout
    bench = json.loads((out / "benchmark-1.json").read_text())
    assert [r["run"] for r in bench["runs"]] == [0, 1], bench["runs"]
    table = json.loads((out / "table2-1.json").read_text())
    assert len(table["cells"]) == 12, table.keys()
