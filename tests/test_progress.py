"""A long graph run shows its progress: the plant logs sim time, steps/s and the time left
every few seconds of wall time, and the launcher shows the newest line on its stderr.

The run is a real-time one: its 12 s of sim time last at least 12 s of wall time on any
machine (each step waits for its wall-clock tick; a loaded machine skips ticks and takes
longer), so the plant passes the 5 s of wall time between progress lines at least twice.
A lockstep run of a fixed length can end before the first line on a fast machine. The
progress lines are the same code in both modes (plant_node.rs ProgressLog), and so is the
launcher's display of them."""

from __future__ import annotations

import re

PROGRESS = re.compile(
    r"^sim\.sh: sim (\d+\.\d) s of 12\.0 s \((\d+) %\), (\d+) steps/s, about (\d+) s to go$", re.M
)


def test_the_launcher_shows_the_plants_progress(launch):
    run = launch(["--duration-s", "12", "--mode", "realtime"])
    rc = run.wait()
    assert rc == 0, run.diagnostics()
    lines = PROGRESS.findall(run.stderr())
    print("progress lines:", lines)
    # The plant logs a line at least every 5 s of its 12 s or more, and the launcher shows
    # the newest one each second: at least one, each once, in order.
    assert lines, run.stderr()
    sims = [float(s) for s, _, _, _ in lines]
    assert sims == sorted(sims) and len(set(sims)) == len(sims), lines
    for sim, percent, rate, _ in lines:
        assert 0.0 < float(sim) < 12.0
        # Both are rounded: the percent to 1, the sim time to 0.1 s (0.42 % of 12 s).
        assert abs(int(percent) - 100 * float(sim) / 12.0) <= 0.5 + 0.42, (sim, percent)
        assert int(rate) > 0
    # The plant's own log has them too, every one the launcher showed.
    plant = run.log("quarter_car")
    assert plant.count("progress: sim") >= max(2, len(lines)), plant
