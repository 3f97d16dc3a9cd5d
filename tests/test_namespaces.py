"""Two graphs in different namespaces on one ROS_DOMAIN_ID do not touch each other: each
paces on its own clock (sim.sh remaps /clock to NS/clock), so each gives the in-process
run of its own scenario bit for bit, although they run at the same time, started apart."""

from __future__ import annotations

import json
import time

from helpers.bags import damp_by_wire

INDICES = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w", "steps")


def in_process(seed: int, duration_s: float) -> dict:
    run = damp_by_wire("simulate", "--seed", str(seed), "--duration-s", repr(duration_s), "--json",
                       timeout_s=120.0)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def test_two_namespaced_graphs_on_one_domain_each_match_their_solo_run(launch):
    duration_s = 10.0
    # Different seeds: a graph that paced on the other's clock, or took its road, would
    # fail or give the other's numbers.
    first = launch(["--namespace", "/car1", "--seed", "1", "--duration-s", repr(duration_s), "--json"],
                   name="car1")
    # Started apart (the failure of the issue: 8 s apart, the first graph's road then paced
    # on the second's /clock from step 0).
    time.sleep(4.0)
    second = launch(["--namespace", "car2", "--seed", "2", "--duration-s", repr(duration_s), "--json"],
                    name="car2")
    assert first.wait() == 0, first.diagnostics()
    assert second.wait() == 0, second.diagnostics()
    for run, seed in ((first, 1), (second, 2)):
        graph = json.loads(run.stdout())
        ref = in_process(seed, duration_s)
        print(f"seed {seed}: graph", {k: graph[k] for k in INDICES}, "in process", {k: ref[k] for k in INDICES})
        for key in INDICES:
            assert graph[key] == ref[key], f"seed {seed}, {key}: graph {graph[key]!r} != in-process {ref[key]!r}"
