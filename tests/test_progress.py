"""A long graph run shows its progress: the plant logs sim time, steps/s and the time left
every few seconds of wall time, and the launcher shows the newest line on its stderr."""

from __future__ import annotations

import re

PROGRESS = re.compile(
    r"^sim\.sh: sim (\d+\.\d) s of 30\.0 s \((\d+) %\), (\d+) steps/s, about (\d+) s to go$", re.M
)


def test_the_launcher_shows_the_plants_progress(launch):
    run = launch(["--duration-s", "30"])
    rc = run.wait(120.0)
    assert rc == 0, run.diagnostics()
    lines = PROGRESS.findall(run.stderr())
    print("progress lines:", lines)
    # 30 s of lockstep take over 5 s of wall time here (at most about 3000 steps/s), so the
    # plant logs at least one progress line, and the launcher shows each once, in order.
    assert lines, run.stderr()
    sims = [float(s) for s, _, _, _ in lines]
    assert sims == sorted(sims) and len(set(sims)) == len(sims), lines
    for sim, percent, rate, _ in lines:
        assert 0.0 < float(sim) < 30.0
        # Both are rounded: the percent to 1, the sim time to 0.1 s (0.17 % of 30 s).
        assert abs(int(percent) - 100 * float(sim) / 30.0) <= 0.5 + 0.17, (sim, percent)
        assert int(rate) > 0
    # The plant's own log has them too, every one the launcher showed.
    plant = run.log("quarter_car")
    assert plant.count("progress: sim") >= len(lines), plant
