#!/usr/bin/env python3
"""Where a lockstep step's time goes, from the step traces of one run
(RUN_DIR/NODE.trace.csv, written with graph.trace_steps > 0; nodes/src/step_trace.rs).

Usage: scripts/step-breakdown.py RUN_DIR [--delay-steps 0|1] [--cpu CPU_JSON] [--json OUT]

Prints the median of every segment of a step over the traced steps: the plant's publish
of damper_stroke and car_state, the hop to each reader (the damper reads damper_stroke,
the controller car_state), each node's computation and publish, the hop back,
the plant's own work until the next car state, and /clock to the road. With CPU_JSON
(from scripts/cpu-of-run.py: the run's steps and each process's CPU seconds) it adds each
process's CPU time per step.

The JSON also holds what is true of any traced run, on any machine, however loaded (what
tests/test_step_options.py checks): over the steps that have every event of the critical
path, the means of its segments add up to the mean step (the segments are a chain from one
car_state to the next: a sum of medians only comes near the median step); and no message
was received before its sender began to publish it (the nodes stamp one clock, the host's
monotonic one, and number their steps alike)."""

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


def mean_us(a: dict[int, int], b: dict[int, int], steps: list[int], shift: int = 0) -> float:
    """Mean of b[k + shift] - a[k] over `steps` [us]."""
    return sum(b[k + shift] - a[k] for k in steps) / len(steps) / 1e3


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
    # The plant's arrival of damper state k, which it reads at step k + 1, under key k.
    received_next = {k - 1: t for k, t in p["damper_received"].items() if k >= 1}
    # (name, sender events, receiver events, step shift, kind)
    specs = [
        ("step (car_state to the next car_state)", p["publish_begin"], p["publish_begin"], 1, "step"),
        ("plant publishes car_state", p["publish_begin"], p["publish_end"], 0, "path"),
        ("  car_state reaches the controller", p["publish_end"], c["state_received"], 0, "ctrl"),
        ("  controller computes", c["state_received"], c["publish_begin"], 0, "ctrl"),
        ("  controller publishes damper_command", c["publish_begin"], c["publish_end"], 0, "ctrl"),
        # With the delay, step k's command is awaited at step k + 1: this is then the slack.
        ("  damper_command reaches the damper" + (" (a step later)" if delayed else ""),
         c["publish_end"], d["command_received"], a.delay_steps, "ctrl"),
        ("damper_stroke reaches the damper", p["publish_end"], d["stroke_received"], 0, "path"),
        ("damper waits for the command after the stroke", d["stroke_received"], d["command_received"], 0, "path"),
        ("damper computes", d["command_received"], d["publish_begin"], 0, "path"),
        ("damper publishes damper_state", d["publish_begin"], d["publish_end"], 0, "path"),
        # The plant reads step k's damper state at step k + 1 (after the road sample, which
        # leads the plant and is there already), advances and publishes car state k + 1.
        # Both rows are indexed by the damper state's step k, so that each step's rows are a
        # chain from car_state k to car_state k + 1 and their sum is that step exactly.
        ("damper_state reaches the plant", d["publish_end"], received_next, 0, "path"),
        ("plant: damper_state to the next car_state", received_next, p["publish_begin"], 1, "path"),
        ("plant publishes /clock (after car_state)", p["publish_end"], p["clock_published"], 0, "side"),
        ("  /clock reaches the road", p["clock_published"], r["clock_received"], 0, "side"),
        ("  road publishes its sample", r["clock_received"], r["publish_end"], 0, "side"),
    ]
    rows = [(name, median_us(x, y, shift), kind) for name, x, y, shift, kind in specs]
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
    # Over the steps that have every event of the step and of its critical-path rows, the
    # means of those rows (the ones printed above) add up to the mean step when the rows
    # are a chain from one car_state to the next.
    needed = [(x, y, shift) for _, x, y, shift, kind in specs if kind in ("path", "step")]
    complete = sorted(k for k in p["publish_begin"] if all(k in x and k + shift in y for x, y, shift in needed))
    if complete:
        result["complete_steps"] = len(complete)
        result["critical_path_mean_sum_us"] = sum(
            mean_us(x, y, complete, shift) for _, x, y, shift, kind in specs if kind == "path")
        result["step_mean_us"] = mean_us(p["publish_begin"], p["publish_begin"], complete, 1)
    # Causality across processes: a message received before its sender began to publish it
    # (sender event, receiver event, the receiver's step shift).
    hops = {"car_state to the controller": (p["publish_begin"], c["state_received"], 0),
            "damper_stroke to the damper": (p["publish_begin"], d["stroke_received"], 0),
            "damper_command to the damper": (c["publish_begin"], d["command_received"], a.delay_steps),
            "damper_state to the plant": (d["publish_begin"], p["damper_received"], 1),
            "/clock to the road (after car_state)": (p["publish_end"], r["clock_received"], 0)}
    result["received_before_sent"] = {
        name: sum(1 for k, t in sent.items() if k + shift in got and got[k + shift] < t)
        for name, (sent, got, shift) in hops.items()}
    result["hops_checked"] = {
        name: sum(1 for k in sent if k + shift in got) for name, (sent, got, shift) in hops.items()}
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
