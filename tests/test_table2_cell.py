"""One Table 2 cell through the ROS 2 graph: the MRD with the fuzzy VSC, poor road,
50 km/h, with the optimiser's parameters as `damp-by-wire report` wrote them
(report/mrd-50kmh-poor.yaml, read after params/).

First the committed report is tied to the code: the in-process runs on the held-out seeds
with that file give the cell's mean and spread of report/table2.json (a stale report, one
left behind by a change of params/ or of the physics, fails here: regenerate it with
`damp-by-wire report --out report`). Then one held-out run goes through the graph in
lockstep and must give the in-process indices bit for bit."""

from __future__ import annotations

import json
import statistics

from helpers.bags import damp_by_wire
from helpers.procs import ROOT

CELL = {"system": "mrd", "speed_kmh": 50, "road": "poor"}
CELL_PARAMS = ROOT / "report" / "mrd-50kmh-poor.yaml"
INDICES = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w")


def scenario(seed: int, duration_s: float) -> list[str]:
    return ["--damper", "mrd", "--controller", "fuzzy", "--road", CELL["road"],
            "--speed-kmh", str(CELL["speed_kmh"]), "--duration-s", repr(duration_s),
            "--seed", str(seed), "--params", str(CELL_PARAMS), "--json"]


def in_process(seed: int, duration_s: float) -> dict:
    run = damp_by_wire("simulate", *scenario(seed, duration_s), timeout_s=120.0)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def close(a: float, b: float, rel: float = 1e-12) -> bool:
    return abs(a - b) <= rel * max(abs(a), abs(b))


def test_report_cell_is_what_simulate_gives():
    table = json.loads((ROOT / "report" / "table2.json").read_text())
    cell = next(c for c in table["cells"]
                if all(c[k] == v for k, v in CELL.items()))
    runs = [in_process(s, table["duration_s"]) for s in table["held_out_seeds"]]
    comfort = [r["comfort_ms2"] for r in runs]
    holding = [r["road_holding_mm"] for r in runs]
    mine = {
        "comfort_ms2": statistics.fmean(comfort),
        "road_holding_mm": statistics.fmean(holding),
        "comfort_spread_ms2": statistics.stdev(comfort),
        "road_holding_spread_mm": statistics.stdev(holding),
        "power_w": statistics.fmean(r["power_w"] for r in runs),
    }
    print("in process:", mine)
    print("table2.json:", {k: cell[k] for k in mine})
    stale = [k for k in mine if not close(mine[k], cell[k], 1e-9)]
    assert not stale, (
        f"report/table2.json differs from `simulate --params {CELL_PARAMS.name}` on the "
        f"held-out seeds in {stale}: regenerate the report (damp-by-wire report --out report)")


def test_report_cell_through_the_graph_in_lockstep(launch):
    table = json.loads((ROOT / "report" / "table2.json").read_text())
    seed = table["held_out_seeds"][0]
    duration_s = table["duration_s"]
    steps = round(duration_s / 0.001)

    run = launch(scenario(seed, duration_s))
    rc = run.wait()
    assert rc == 0, run.diagnostics()
    graph = json.loads(run.stdout())
    ref = in_process(seed, duration_s)
    print("graph:     ", {k: graph[k] for k in INDICES})
    print("in process:", {k: ref[k] for k in INDICES})
    assert graph["steps"] == ref["steps"] == steps
    for key in INDICES:
        assert graph[key] == ref[key], f"{key}: graph {graph[key]!r} != in-process {ref[key]!r}"


def test_readme_shows_the_committed_table():
    """README's copy of Table 2 is report/table2.txt's table (a regenerated report whose
    README copy was not updated fails here)."""
    table = (ROOT / "report" / "table2.txt").read_text().split("\n\nindex minimised")[0].rstrip("\n")
    readme = (ROOT / "README.md").read_text()
    start = readme.index("```\nTable 2: ours (held-out seeds") + len("```\n")
    copy = readme[start:readme.index("\n```", start)]
    assert copy == table, "README.md's Table 2 differs from report/table2.txt: copy the table across"


def test_a_constant_input_cell_is_what_simulate_gives_with_the_passive_law():
    """A cell that holds its damper's best constant input (marked * in the table) is
    reproduced by its parameter file with `--controller passive`, as the report says."""
    table = json.loads((ROOT / "report" / "table2.json").read_text())
    held = [c for c in table["cells"] if c["law"] == "constant_input"]
    assert held, "no cell holds a constant input: this test has nothing to check"
    cell = held[0]
    params = ROOT / "report" / f"{cell['system']}-{cell['speed_kmh']}kmh-{cell['road']}.yaml"
    comfort = []
    for seed in table["held_out_seeds"]:
        run = damp_by_wire("simulate", "--damper", cell["system"], "--controller", "passive",
                           "--road", cell["road"], "--speed-kmh", str(cell["speed_kmh"]),
                           "--duration-s", repr(table["duration_s"]), "--seed", str(seed),
                           "--params", str(params), "--json", timeout_s=120.0)
        assert run.returncode == 0, run.stderr
        comfort.append(json.loads(run.stdout)["comfort_ms2"])
    print(cell["system"], cell["speed_kmh"], cell["road"], statistics.fmean(comfort), cell["comfort_ms2"])
    assert close(statistics.fmean(comfort), cell["comfort_ms2"], 1e-9), (comfort, cell["comfort_ms2"])


def test_report_json_says_which_law_and_the_best_constant_input():
    """Every semi-active cell of the committed report carries the best constant input of its
    damper and, on the held-out seeds, is no worse than it (issue 11's third target)."""
    table = json.loads((ROOT / "report" / "table2.json").read_text())
    semi = [c for c in table["cells"] if c["system"] != "passive"]
    assert len(semi) == 8
    for c in semi:
        k = c["best_constant_input"]
        assert set(k) >= {"input", "input_key", "comfort_ms2", "road_holding_mm", "index"}, k
        assert c["law"] in ("fuzzy", "constant_input"), c["law"]
        assert c["worse_than_constant_input"] is (c["held_out_index"] > k["index"]), c
        assert c["worse_than_constant_input"] is False, (c["system"], c["speed_kmh"], c["road"], c["held_out_index"], k)
