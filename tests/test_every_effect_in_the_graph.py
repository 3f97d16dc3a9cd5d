"""Every effect of the library runs in the lockstep graph and gives simulate's numbers bit
for bit (issue 20, part 2): the damper strokes on the plant's damper_stroke (the car's true
motion) in the graph as in process, so a sensor effect (a bias, a low-pass, a delay of
car_state) changes only what the controller and the record see, and state_delay runs in
the graph.

The effects and their parameters come from the binary's own catalogue (`damp-by-wire
effects --json`), so an effect added to the registry is tested here without an edit. Each
runs at three quarters of its benchmark range (or of its fit range where it has none: the
middle of a range symmetric about the neutral value would be the neutral value) on a damper
it acts on, one effect per run, on a rough road (ISO 8608 class E at 90 km/h) where even a
threshold effect (the tyre lifting off) acts within the run."""

from __future__ import annotations

import json
import pytest

from helpers.bags import damp_by_wire

INDICES = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w", "comfort_wk_ms2",
           "vdv_m_s175", "steps", "samples")
DURATION = ["--duration-s", "1.5", "--set", "simulation.settle_time_s:=0.5", "--seed", "3",
            "--road", "iso8608:E", "--speed-kmh", "90"]


def _catalogue() -> list[dict]:
    out = damp_by_wire("effects", "--json", timeout_s=60.0)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


def _three_quarters(lo: float, hi: float, log: bool) -> float:
    return lo * (hi / lo) ** 0.75 if log else lo + 0.75 * (hi - lo)


def _sets(effect: dict) -> list[str]:
    """`--set NODE.effects.NAME.PARAM:=VALUE` for the effect at 3/4 of its range."""
    node, name = effect["node"], effect["effect"]
    if not effect["parameters"]:
        return ["--set", f"{node}.effects.{name}.enabled:=true"]
    sets = []
    for p in effect["parameters"]:
        bench = p["benchmark"]
        if bench is not None:
            (lo, hi), log = bench["range"], bench["log_scale"]
        else:
            (lo, hi), log = p["fit"], p["fit_log_scale"]
        sets += ["--set", f"{node}.effects.{name}.{p['name']}:={_three_quarters(lo, hi, log)!r}"]
    return sets


CATALOGUE = _catalogue()


def test_the_catalogue_lists_every_block_and_the_sensor_effects_this_test_is_about():
    names = {e["effect"] for e in CATALOGUE}
    # The sensor effects were the ones the graph got wrong (issue 20): they must be here.
    assert {"accel_bias", "accel_lowpass", "state_delay"} <= names, names
    assert {e["block"] for e in CATALOGUE} >= {"drive", "damper", "plant", "sensors"}


@pytest.mark.parametrize("effect", CATALOGUE, ids=[e["effect"] for e in CATALOGUE])
def test_the_graph_equals_simulate_with_the_effect_on(effect, launch):
    damper = "mrd" if "mrd" in effect["dampers"] else effect["dampers"][0]
    scenario = ["--damper", damper, *DURATION, *_sets(effect)]
    run = launch([*scenario, "--json"])
    assert run.wait(180.0) == 0, run.diagnostics()
    graph = json.loads(run.stdout())
    sim = damp_by_wire("simulate", *scenario, "--json", timeout_s=120.0)
    assert sim.returncode == 0, sim.stderr
    ref = json.loads(sim.stdout)
    nominal = damp_by_wire("simulate", "--damper", damper, *DURATION, "--json", timeout_s=120.0)
    assert nominal.returncode == 0, nominal.stderr
    base = json.loads(nominal.stdout)
    print(effect["effect"], {k: (graph[k], ref[k]) for k in ("comfort_ms2", "travel_mm")})
    for key in INDICES:
        assert graph[key] == ref[key], (
            f"{effect['effect']}: {key} graph {graph[key]!r} != simulate {ref[key]!r}")
    # The effect acts: some index moves off the nominal model's.
    assert any(ref[k] != base[k] for k in INDICES), f"{effect['effect']} changed nothing"
    if effect["block"] == "sensors" and effect["effect"].startswith("accel_"):
        # An accelerometer's error reaches neither the damper (it strokes on the car) nor
        # the fuzzy VSC (it reads the deflection and its rate): travel and power are the
        # nominal's. (A state delay reaches the controller, so it moves the damper too.)
        assert (ref["travel_mm"], ref["power_w"]) == (base["travel_mm"], base["power_w"]), (
            effect["effect"], ref, base)
