#!/usr/bin/env python3
"""Where a lockstep step's time goes, from the step traces of one run
(RUN_DIR/NODE.trace.csv, written with graph.trace_steps > 0; nodes/src/step_trace.rs).

Usage: scripts/step-breakdown.py RUN_DIR [--delay-steps 0|1] [--cpu CPU_JSON] [--json OUT]

Prints the median of every segment of a step over the traced steps: the plant's publish
of damper_stroke and car_state, the hop to each reader (the damper reads damper_stroke,
the controller car_state), each node's computation and publish, the hop back,
the plant's own work until the next car state, and /clock to the road. With CPU_JSON
(from scripts/cpu-of-run.py: the run's steps and each process's CPU seconds) it adds each
process's CPU time per step."""

from __future__ import annotations

import argparse
import csv
import json
import statistics
from collections import defaultdict
from pathlib import Path


def load(run: Path, node: str) -> dict[str, dict[int, int]]:
    """event -> step -> ns (the first stamp of an event in a step)."""
    out: dict[str, dict[int, int]] = defaultdict(dict)
    path = run / f"{node}.trace.csv"
    if not path.exists():
        return out
    with path.open() as f:
        for row in csv.DictReader(f):
            out[row["event"]].setdefault(int(row["step"]), int(row["ns"]))
    return out


def median_us(a: dict[int, int], b: dict[int, int], shift: int = 0) -> float | None:
    """Median of b[k + shift] - a[k] over the steps both hold [us]."""
    d = [(b[k + shift] - a[k]) / 1e3 for k in a if k + shift in b]
    return statistics.median(d) if d else None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("run", type=Path)
    ap.add_argument("--delay-steps", type=int, default=0, choices=(0, 1))
    ap.add_argument("--cpu", type=Path)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args()
    p, c, d, r = (load(a.run, n) for n in ("quarter_car", "controller", "damper", "road_generator"))
    if not p["publish_begin"]:
        raise SystemExit(f"no step trace in {a.run} (run with --set graph.trace_steps:=N)")
    steps = len(p["publish_begin"])
    delayed = a.delay_steps == 1
    rows = [
        ("step (car_state to the next car_state)", median_us(p["publish_begin"], p["publish_begin"], 1), "step"),
        ("plant publishes car_state", median_us(p["publish_begin"], p["publish_end"]), "path"),
        ("  car_state reaches the controller", median_us(p["publish_end"], c["state_received"]), "ctrl"),
        ("  controller computes", median_us(c["state_received"], c["publish_begin"]), "ctrl"),
        ("  controller publishes damper_command", median_us(c["publish_begin"], c["publish_end"]), "ctrl"),
        # With the delay, step k's command is awaited at step k + 1: this is then the slack.
        ("  damper_command reaches the damper" + (" (a step later)" if delayed else ""),
         median_us(c["publish_end"], d["command_received"], a.delay_steps), "ctrl"),
        ("damper_stroke reaches the damper", median_us(p["publish_end"], d["stroke_received"]), "path"),
        ("damper waits for the command after the stroke", median_us(d["stroke_received"], d["command_received"]), "path"),
        ("damper computes", median_us(d["command_received"], d["publish_begin"]), "path"),
        ("damper publishes damper_state", median_us(d["publish_begin"], d["publish_end"]), "path"),
        # The plant reads step k's damper state at step k + 1 (after the road sample, which
        # leads the plant and is there already), advances and publishes car state k + 1.
        ("damper_state reaches the plant", median_us(d["publish_end"], p["damper_received"], 1), "path"),
        ("plant: damper_state to the next car_state", median_us(p["damper_received"], p["publish_begin"]), "path"),
        ("plant publishes /clock (after car_state)", median_us(p["publish_end"], p["clock_published"]), "side"),
        ("  /clock reaches the road", median_us(p["clock_published"], r["clock_received"]), "side"),
        ("  road publishes its sample", median_us(r["clock_received"], r["publish_end"]), "side"),
    ]
    print(f"{steps} traced steps; the damper {'applies the previous step' if delayed else 'waits for this step'}'s command")
    width = max(len(k) for k, _, _ in rows)
    path_sum = 0.0
    for name, v, kind in rows:
        shown = "-" if v is None else f"{v:8.1f} us"
        tag = {"path": " (critical path)", "ctrl": " (controller branch)", "side": " (beside the path)"}.get(kind, "")
        print(f"{name:<{width}} {shown}{tag}")
        if kind == "path" and v is not None:
            path_sum += v
    print(f"{'sum of the critical-path medians':<{width}} {path_sum:8.1f} us")
    result = {"steps": steps, "segments_us": {k: v for k, v, _ in rows}, "critical_path_sum_us": path_sum}
    if a.cpu:
        cpu = json.loads(a.cpu.read_text())
        per_step = {name: s / cpu["steps"] * 1e6 for name, s in cpu["cpu_s"].items()}
        print("CPU time per step, whole run:")
        for name, us in sorted(per_step.items()):
            print(f"  {name:<{width - 2}} {us:8.1f} us")
        print(f"  {'all processes':<{width - 2}} {sum(per_step.values()):8.1f} us (2 cores: {sum(per_step.values()) / 2:.1f} us of wall time at the least)")
        result["cpu_us_per_step"] = per_step
    if a.json:
        a.json.write_text(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
