"""Values from the wire are checked by their receiver: an outside damper that sends a
force of NaN (or 1e12 N, or 20 kN: over four times what the passive damper of 1500 N s/m
gives at the 1 m/s floor of its capacity, graph.damper_force_bound_multiple) at step 50
stops the plant at that step, with an error that names the topic, the step, the field and
the value, and the launcher shows it as the cause."""

from __future__ import annotations

import math

import pytest

from helpers.rosprobe import deep_qos

BAD_STEP = 50


@pytest.mark.parametrize("bad,shown", [(math.nan, "NaN"), (1e12, "1000000000000"), (2e4, "20000")],
                         ids=["nan", "1e12", "beyond_capacity"])
def test_a_bad_force_on_the_wire_stops_the_plant_naming_it(ros, launch, bad, shown):
    from suspension_msgs.msg import DamperState, DamperStroke

    node = ros.node("outside_damper")
    pub = node.create_publisher(DamperState, "/damper_state", deep_qos())
    errors = []

    def on_state(state):
        try:
            d = DamperState()
            d.header.stamp = state.header.stamp
            d.step = state.step
            d.kind = DamperState.KIND_PASSIVE
            d.force_n = bad if state.step == BAD_STEP else -1500.0 * state.suspension_velocity_m_s
            pub.publish(d)
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(repr(e))

    ros.start_spinning()
    run = launch(["--without", "damper", "--damper", "passive", "--duration-s", "4"])
    assert run.wait_for(lambda: pub.get_subscription_count() >= 1), \
        "the plant never subscribed to /damper_state:\n" + run.diagnostics()
    # The damper's place: it strokes on the plant's damper_stroke (the plant waits for its
    # reader before step 0).
    node.create_subscription(DamperStroke, "/damper_stroke", on_state, deep_qos())
    rc = run.wait()
    err = run.stderr()
    print(f"launcher exit {rc}; stderr:\n{err}")
    assert not errors, errors[:5]
    assert rc is not None and rc != 0, run.diagnostics()
    # The launcher names the plant and shows its error: topic, step, field, value.
    assert "node quarter_car" in err, err
    for needle in ("damper_state", f"step {BAD_STEP}", "`force_n`", f"is {shown};"):
        assert needle in err, f"{needle!r} not in:\n{err}"
    if bad == 2e4:
        assert "expected a magnitude of at most 6000.0 N (graph.damper_force_bound_multiple 4 x the damper's capacity 1500.0 N" in err, err
    # No indices were written for a run that did not finish.
    assert not (run.run_dir / "indices.json").exists()
