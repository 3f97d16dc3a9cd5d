"""graph.observers: every publisher waits for that many readers beyond the graph's own
before its first message (README, "The lockstep protocol"). /clock has no reader of the
graph's own that the plant requires, so with graph.observers:=1 it must wait for the
observer's /clock reader."""

from __future__ import annotations

from helpers.rosprobe import Recorder


def test_plant_waits_for_the_clock_observer(ros, launch):
    from suspension_msgs.msg import CarState, DamperCommand, DamperState

    probe = ros.node("observer_probe")
    rec = Recorder(probe)
    # An observer of every data topic the graph publishes here, but not (yet) of /clock;
    # no road at all, so the plant cannot step either way.
    rec.subscribe("/car_state", CarState)
    rec.subscribe("/damper_state", DamperState)
    rec.subscribe("/damper_command", DamperCommand)
    ros.start_spinning()
    run = launch(["--without", "road_generator", "--duration-s", "2",
                  "--set", "graph.observers:=1", "--set", "graph.start_timeout_s:=3"])
    rc = run.wait(30.0)
    log = run.log("quarter_car")
    print(log)
    assert rc is not None and rc != 0, run.diagnostics()
    # The plant must still be waiting for the /clock observer when its start timeout
    # expires, and say so.
    assert "graph matched" not in log, (
        "the plant went past its start wait without an observer on /clock:\n" + log
    )
    assert "/clock has" in log and "matched readers" in log, log
