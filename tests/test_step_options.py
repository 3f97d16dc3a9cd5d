"""The lockstep options of item 7: a command applied from the next step
(simulation.command_delay_steps:=1) and /clock every M steps (graph.clock_period_steps),
bit-identical to simulate with the same delay; and the step trace
(graph.trace_steps) that scripts/step-breakdown.py turns into the step's breakdown."""

from __future__ import annotations

import json
import subprocess
import sys

from helpers.bags import damp_by_wire, metadata
from helpers.procs import ROOT
from test_namespaces import INDICES

DELAYED = ["--set", "simulation.command_delay_steps:=1"]


def test_the_delayed_command_and_a_sparser_clock_match_simulate_bit_for_bit(launch, tmp_path):
    duration_s = 4.0
    bag = tmp_path / "bag"
    run = launch([*DELAYED, "--set", "graph.clock_period_steps:=10", "--duration-s", repr(duration_s),
                  "--record", str(bag), "--json"])
    assert run.wait() == 0, run.diagnostics()
    graph = json.loads(run.stdout())
    sim = damp_by_wire("simulate", *DELAYED, "--duration-s", repr(duration_s), "--json", timeout_s=120.0)
    assert sim.returncode == 0, sim.stderr
    ref = json.loads(sim.stdout)
    same = damp_by_wire("simulate", "--duration-s", repr(duration_s), "--json", timeout_s=120.0)
    undelayed = json.loads(same.stdout)
    print("graph", {k: graph[k] for k in INDICES}, "in process", {k: ref[k] for k in INDICES})
    for key in INDICES:
        assert graph[key] == ref[key], f"{key}: graph {graph[key]!r} != in-process {ref[key]!r}"
    # The delay is a different controller: it must change the result.
    assert ref["comfort_ms2"] != undelayed["comfort_ms2"]
    assert "published 400 /clock samples, one every 10 steps" in run.log("quarter_car")
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in metadata(bag)["topics_with_message_count"]}
    assert counts["/clock"] == 400 and counts["/car_state"] == 4000, counts


def test_a_traced_run_gives_the_breakdown_of_a_step(launch, tmp_path):
    run = launch(["--duration-s", "3", "--set", "graph.trace_steps:=500"])
    assert run.wait() == 0, run.diagnostics()
    for node in ("quarter_car", "controller", "damper", "road_generator"):
        lines = (run.run_dir / f"{node}.trace.csv").read_text().splitlines()
        assert lines[0] == "step,event,ns" and len(lines) > 500, (node, len(lines))
    out = tmp_path / "breakdown.json"
    shown = subprocess.run([sys.executable, str(ROOT / "scripts" / "step-breakdown.py"), str(run.run_dir),
                            "--json", str(out)], capture_output=True, text=True, timeout=60)
    assert shown.returncode == 0, shown.stderr
    print(shown.stdout)
    b = json.loads(out.read_text())
    assert b["steps"] == 500
    seg = b["segments_us"]
    step = seg["step (car_state to the next car_state)"]
    assert step > 0 and all(v is not None for v in seg.values()), seg
    # The critical path's rows are a chain from one car_state to the next: over the steps
    # that have all their events (the last traced step has no next car_state), their means
    # add up to the mean step, exactly but for rounding. (Their medians only come near the
    # median step, by how much depends on the machine's load: printed, not checked.)
    assert b["complete_steps"] >= b["steps"] - 1, b
    mean_step = b["step_mean_us"]
    assert mean_step > 0 and abs(b["critical_path_mean_sum_us"] - mean_step) <= 1e-6 * mean_step, (
        b["critical_path_mean_sum_us"], mean_step)
    # The nodes stamp one clock (the host's monotonic one) and number their steps alike:
    # no message was received before its sender began to publish it, on any hop.
    assert all(n >= b["steps"] - 1 for n in b["hops_checked"].values()), b["hops_checked"]
    assert not any(b["received_before_sent"].values()), b["received_before_sent"]
    print(f"median step {step:.1f} us, sum of the critical-path medians {b['critical_path_sum_us']:.1f} us")
