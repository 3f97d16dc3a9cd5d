"""The committed ladder and calibrated-car report tied to the code, and a classic
semi-active law through the graph.

- report/ladder.json: the MRD's skyhook row on the poor road at 50 km/h is what `simulate
  --controller skyhook` gives with the row's coefficient on the held-out seeds;
- report/calibrated/table2.json: its passive cell at 50 km/h on the poor road is what
  `simulate --params params/cars/calibrated.yaml <cell file>` gives, so the calibrated car
  of the report is the committed parameter set;
- the skyhook law runs in the lockstep graph bit for bit as in process (the controller
  node runs the same law as the in-process runner).

A stale report fails here: regenerate it with `damp-by-wire report --out report`."""

from __future__ import annotations

import json
import statistics

from helpers.bags import damp_by_wire
from helpers.procs import ROOT

INDICES = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w")
CALIBRATED_CAR = ROOT / "params" / "cars" / "calibrated.yaml"


def simulate(*flags: str) -> dict:
    run = damp_by_wire("simulate", *flags, "--json", timeout_s=120.0)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def close(a: float, b: float, rel: float = 1e-9) -> bool:
    return abs(a - b) <= rel * max(abs(a), abs(b))


def skyhook_row() -> tuple[dict, dict]:
    ladder = json.loads((ROOT / "report" / "ladder.json").read_text())
    cell = next(c for c in ladder["cells"] if c["speed_kmh"] == 50 and c["road"] == "poor")
    mrd = next(d for d in cell["dampers"] if d["damper"] == "mrd")
    row = next(r for r in mrd["references"]
               if r["law"] == "skyhook" and r["actuator"] == "damper")
    return row, json.loads((ROOT / "report" / "table2.json").read_text())


def skyhook_flags(row: dict, seed: int, duration_s: float) -> list[str]:
    (key, value), = row["parameters"]
    assert key == "controller.classic.skyhook_damping_n_s_per_m", key
    node, _, name = key.partition(".")
    return ["--damper", "mrd", "--controller", "skyhook", "--road", "poor", "--speed-kmh", "50",
            "--seed", str(seed), "--duration-s", repr(duration_s),
            "--set", f"{node}.{name}:={value!r}"]


def test_the_ladders_skyhook_row_is_what_simulate_gives():
    row, table = skyhook_row()
    runs = [simulate(*skyhook_flags(row, s, table["duration_s"])) for s in table["held_out_seeds"]]
    comfort = statistics.fmean(r["comfort_ms2"] for r in runs)
    holding = statistics.fmean(r["road_holding_mm"] for r in runs)
    print(f"skyhook row: comfort {row['comfort_ms2']} / {comfort}, "
          f"road holding {row['road_holding_mm']} / {holding}")
    assert close(comfort, row["comfort_ms2"]) and close(holding, row["road_holding_mm"]), (
        "report/ladder.json differs from simulate --controller skyhook on the held-out seeds: "
        "regenerate the report (damp-by-wire report --out report)")


def test_the_calibrated_cars_passive_cell_is_what_simulate_gives():
    table = json.loads((ROOT / "report" / "calibrated" / "table2.json").read_text())
    assert table["car"] == "calibrated"
    cell = next(c for c in table["cells"]
                if c["system"] == "passive" and c["speed_kmh"] == 50 and c["road"] == "poor")
    cell_file = ROOT / "report" / "calibrated" / "passive-50kmh-poor.yaml"
    runs = [simulate("--damper", "passive", "--road", "poor", "--speed-kmh", "50",
                     "--seed", str(s), "--duration-s", repr(table["duration_s"]),
                     "--params", str(CALIBRATED_CAR), str(cell_file))
            for s in table["held_out_seeds"]]
    comfort = statistics.fmean(r["comfort_ms2"] for r in runs)
    holding = statistics.fmean(r["road_holding_mm"] for r in runs)
    print(f"calibrated passive 50 km/h poor: comfort {cell['comfort_ms2']} / {comfort}, "
          f"road holding {cell['road_holding_mm']} / {holding} (paper "
          f"{cell['paper_comfort_ms2']}, {cell['paper_road_holding_mm']})")
    assert close(comfort, cell["comfort_ms2"]) and close(holding, cell["road_holding_mm"]), (
        "report/calibrated/table2.json differs from simulate with params/cars/calibrated.yaml: "
        "regenerate the report (damp-by-wire report --out report)")


def test_skyhook_through_the_graph_in_lockstep(launch):
    row, _ = skyhook_row()
    flags = skyhook_flags(row, seed=7, duration_s=4.0)
    run = launch([*flags, "--json"])
    rc = run.wait()
    assert rc == 0, run.diagnostics()
    graph = json.loads(run.stdout())
    ref = simulate(*flags)
    print("graph:     ", {k: graph[k] for k in INDICES})
    print("in process:", {k: ref[k] for k in INDICES})
    assert graph["steps"] == ref["steps"] == 4000
    for key in INDICES:
        assert graph[key] == ref[key], f"{key}: graph {graph[key]!r} != in-process {ref[key]!r}"
