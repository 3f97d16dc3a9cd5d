"""`damp-by-wire diagnose` on bags it did not write itself: the lockstep graph's own bag
shows no gap; a bag written by the rosbags
library (no metadata of our recorder, the period taken from the stamps) diagnoses as ours
does, and a bag the real-time graph recorded (real DDS latency) shows a delay in the loop
of the size the plant measured."""

from __future__ import annotations

import json
import math
import re
import subprocess
from collections import Counter
from pathlib import Path

from helpers.bags import MSG_DIR, metadata
from helpers.procs import BIN_DIR, HANG_S, ROOT

CLI = BIN_DIR / "damp-by-wire"
# The effects that put time into the loop, and their time parameter. A latency that jitters
# from step to step acts as a delay smeared over its spread, which a first-order lag of
# the same size fits as well as a pure delay: both count.
TIMING_EFFECTS = {"command_delay": "delay_s", "coil_lag": "time_constant_s", "state_delay": "delay_s"}


def cli(*args: str, timeout_s: float = HANG_S) -> subprocess.CompletedProcess:
    done = subprocess.run([str(CLI), *args], cwd=str(ROOT), capture_output=True, text=True,
                          timeout=timeout_s, stdin=subprocess.DEVNULL)
    assert done.returncode == 0, f"{args} failed ({done.returncode}):\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


def diagnose_json(bag: Path) -> dict:
    return json.loads(cli("diagnose", str(bag), "--json").stdout)


def command_lags(bag: Path) -> list[int]:
    """Per damper record of `bag`, step - command_step: how many steps old the command it
    answered was."""
    return [step - command_step for step, command_step in damper_steps(bag)]


def damper_steps(bag: Path) -> list[tuple[int, int]]:
    """Per damper record of `bag`, in the bag's order, its step and its command_step."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    for f in sorted(Path(MSG_DIR).glob("*.msg")):
        store.register(get_types_from_msg(f.read_text(), f"suspension_msgs/msg/{f.stem}"))
    with AnyReader([bag], default_typestore=store) as r:
        conns = [c for c in r.connections if c.topic == "/damper_state"]
        return [(m.step, m.command_step)
                for m in (r.deserialize(raw, c.msgtype) for c, _, raw in r.messages(connections=conns))]


def rewrite_with_rosbags(src: Path, dst: Path) -> int:
    """Copies every message of `src` into a new rosbag2 MCAP bag written by rosbags, with
    the message definitions of msgs/ registered from the .msg files (rosbags' own types
    for /clock); returns the number of messages."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    for msg in sorted(MSG_DIR.glob("*.msg")):
        store.register(get_types_from_msg(msg.read_text(), f"suspension_msgs/msg/{msg.stem}"))
    count = 0
    with AnyReader([src], default_typestore=get_typestore(Stores.EMPTY)) as reader, \
            Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        out = {c.topic: writer.add_connection(c.topic, c.msgtype, typestore=store) for c in reader.connections}
        for c, timestamp, raw in reader.messages():
            writer.write(out[c.topic], timestamp, bytes(raw))
            count += 1
    return count


def test_a_bag_written_by_rosbags_diagnoses_as_ours(tmp_path):
    ours = tmp_path / "ours"
    cli("make-measured", "--effect", "mount_compliance:stiffness_n_per_m=2e5", "--duration-s", "30",
        "--seed", "4", "--out", str(ours))
    theirs = tmp_path / "theirs"
    n = rewrite_with_rosbags(ours, theirs)
    assert n > 4 * 29_000, n
    meta = metadata(theirs)
    assert "control_period_s" not in json.dumps(meta.get("custom_data") or {}), meta.get("custom_data")
    assert metadata(ours)["custom_data"], "our writer's metadata should carry the period"

    a, b = diagnose_json(ours), diagnose_json(theirs)
    print("ours:", a["verdict"], "\ntheirs:", b["verdict"])
    assert a["verdict"]["status"] == "explained", a["verdict"]
    assert b["verdict"] == a["verdict"]
    assert b["located_block"] == a["located_block"] == "damper"
    assert b["blocks"] == a["blocks"]
    assert b["gap"]["indices"] == a["gap"]["indices"]
    assert b["shrink"] == a["shrink"]


def test_a_real_time_bag_shows_the_loop_latency_as_a_delay(launch, tmp_path):
    """Issue 20 part 3: a real-time bag diagnosed against the lockstep model finds a delay in
    the drive of the size of the command's recorded age, names it `explained` or `partial`
    wherever the age's jitter leaves a constant delay a clear share of the gap, and never
    names a damper effect. Every bound is relative to what the same run recorded (issue
    23): on a loaded machine the age grows and jitters, and the bounds follow it."""
    bag = tmp_path / "realtime"
    run = launch(["--mode", "realtime", "--duration-s", "20", "--record", str(bag)])
    assert run.wait() == 0, run.diagnostics()
    latency = json.loads((run.run_dir / "latency.json").read_text())
    d = diagnose_json(bag)
    print("latency.json:", latency)
    print("verdict:", d["verdict"], "located:", d["located_block"])
    # The first pass's candidates (a second pass, after an effect was kept, repeats names).
    first: dict[str, dict] = {}
    for c in d["candidates"]:
        print("candidate", c["effect"], c["parameters"], c["holdout_nrmse_before"], c["holdout_nrmse_after"])
        first.setdefault(c["effect"], c)
    # Each damper record carries the stroke it was computed from (its step and stamp) and
    # the command it answered (command_step); the reader pairs the damper's force with that
    # stroke, the plant's with what had arrived. The damper and the controller step once
    # per plant step, as their input arrives (harness::Pace::Arrival), so the drive runs on
    # the plant's time and the command's age when the damper applied it, a = step -
    # command_step steps, is the only lag the graph adds to the drive. The rest of the loop
    # latency (the force's hop back to the plant) is the plant's input, which its replay
    # takes as applied.
    records = damper_steps(bag)
    ages = [step - command_step for step, command_step in records]
    custom = metadata(bag)["custom_data"]
    step_s = float(custom["control_period_s"])
    steps = round(float(custom["duration_s"]) / step_s)
    mean_age = sum(ages) / len(ages)
    mean_square_age = sum(a * a for a in ages) / len(ages)
    print("command age histogram (steps):", sorted(Counter(ages).items()))
    print(f"recorded command age: mean {mean_age * step_s * 1e3:.3f} ms over {len(ages)} records; "
          f"loop latency median {latency['median_s'] * 1e3:.3f} ms")
    # One damper record per plant step that reached it: none repeated (a damper on a timer
    # of its own repeated strokes), and with those its log says never arrived, every step.
    stepped = [step for step, _ in records]
    assert len(set(stepped)) == len(stepped), "a stroke was stepped on twice"
    damper_log = run.log("damper")
    done = re.search(rf"finished {steps} steps|finished with the last of {steps} steps: (\d+) stepped on, (\d+) never arrived",
                     damper_log)
    assert done, f"the damper did not run to the plant's last step:\n{damper_log[-2000:]}"
    on, lost = (len(stepped), 0) if done.group(1) is None else (int(done.group(1)), int(done.group(2)))
    print(f"damper: {on} steps stepped on, {lost} strokes lost, {len(stepped)} records")
    assert on == len(stepped) and on + lost == steps, (on, lost, len(stepped), steps)
    assert mean_age > 0.0, "the command reached the damper with no age in real time"
    assert d["verdict"]["status"] != "none", "the real-time loop's latency went unseen"
    drive = {name: c for name, c in first.items() if c["block"] == "drive"}
    assert drive, f"the drive block was not searched: {sorted(first)}"
    best = min(drive.values(), key=lambda c: c["holdout_nrmse_after"] / c["holdout_nrmse_before"])
    assert best["effect"] in TIMING_EFFECTS, f"the drive block's best candidate is {best['effect']}, not a timing effect"
    found = best["parameters"][TIMING_EFFECTS[best["effect"]]]
    # Its size: the recorded mean age (least squares on a residual ~ (a - delay)·du/dt).
    assert 0.5 * mean_age * step_s <= found <= 1.5 * mean_age * step_s + 0.0005, (best, mean_age)
    # How much a constant delay can remove of a jittering age, from the same record: the
    # residual left is ~ (a - mean a)·du/dt, its RMS a fraction sqrt(var a / mean a²) of
    # the nominal one's, less where the coil averages the age over its time constant.
    # Margin 0.1 for the rest of the drive's residual.
    left = math.sqrt(max(mean_square_age - mean_age**2, 0.0) / mean_square_age)
    ratio = best["holdout_nrmse_after"] / best["holdout_nrmse_before"]
    print(f"held-out NRMSE after/before {ratio:.3f}; the age's jitter alone would leave {left:.3f}")
    assert ratio <= left + 0.1, (best, left)
    # Named, as explained or partial, wherever the record's age leaves a constant delay a
    # clear share to remove: the diagnosis keeps an effect that removes at least half the
    # held-out gap (diagnose.rs CLEAR_MARGIN, 0.5), and the jitter alone lets a delay
    # remove 1 - left² of it; with a margin of 0.1, a record whose age allows 60 % must be
    # named. Under heavy load the age jitters more than a constant delay can follow (a
    # loaded CI machine: mean 3.2 ms, left 0.84), and `unexplained` is then the truth.
    # Either way only timing effects may be named: force and stroke are in step, so a
    # damper effect (mount_compliance's lag c/k fits a misalignment of force and stroke
    # best) would be a false attribution.
    named = [(e["effect"], e["block"]) for e in d["verdict"]["effects"]]
    assert all(name in TIMING_EFFECTS for name, _ in named), f"a real-time bag explained by {named}"
    if 1.0 - left**2 >= 0.6:
        assert d["verdict"]["status"] in ("explained", "partial"), (d["verdict"], left)
        assert any(block == "drive" and name in TIMING_EFFECTS for name, block in named), named
    else:
        print(f"the age's jitter leaves a constant delay {100 * (1 - left**2):.0f} % of the gap: "
              f"verdict {d['verdict']['status']} not required to name it")


def test_a_lockstep_graph_bag_has_no_gap(launch, tmp_path):
    """The lockstep graph computes what the model computes: its bag, diagnosed against the
    same parameters, shows no gap in any block (no false alarm on noiseless data)."""
    bag = tmp_path / "lockstep"
    run = launch(["--duration-s", "20", "--record", str(bag)])
    assert run.wait() == 0, run.diagnostics()
    d = diagnose_json(bag)
    print("verdict:", d["verdict"], [(b["block"], b["nrmse"], b["significant"]) for b in d["blocks"]])
    assert d["verdict"]["status"] == "none", d["verdict"]
    assert d["located_block"] is None
    assert {b["block"] for b in d["blocks"]} >= {"controller", "drive", "damper", "plant"}
    assert not any(b["significant"] for b in d["blocks"]), d["blocks"]


def test_a_production_bag_is_read_and_says_what_its_sensors_leave_out(tmp_path):
    """make-measured --sensors production writes what a production car logs (issue 21): no
    /road_profile, NaN in the fields no production sensor measures. diagnose reads it
    without refusing it, names the sensor set, says which blocks it cannot replay and why,
    and prints no NaN where it cannot compute a figure."""
    bag = tmp_path / "production"
    cli("make-measured", "--sensors", "production", "--duration-s", "8", "--damper", "mrd", "--out", str(bag))
    topics = {t["topic_metadata"]["name"] for t in metadata(bag)["topics_with_message_count"]}
    assert "/road_profile" not in topics and "/car_state" in topics and "/damper_state" in topics, topics
    d = diagnose_json(bag)
    print("sensors:", d["sensors"], "\nverdict:", d["verdict"])
    assert d["sensors"]["set"] == "production", d["sensors"]
    for channel in ("road_profile", "damper_state.force_n", "car_state.sprung_velocity_m_s",
                    "car_state.tyre_deflection_m", "car_state.suspension_velocity_m_s"):
        assert channel in d["sensors"]["unmeasured"], (channel, d["sensors"])
    for channel in ("car_state.sprung_acceleration_m_s2", "car_state.suspension_deflection_m",
                    "damper_state.current_a", "damper_command"):
        assert channel not in d["sensors"]["unmeasured"], (channel, d["sensors"])
    not_replayed = {n["block"]: n["missing"] for n in d["sensors"]["not_replayed"]}
    assert "road_profile" in not_replayed.get("plant", []), not_replayed
    assert "damper_state.force_n" in not_replayed.get("damper", []), not_replayed
    assert "drive" not in not_replayed, not_replayed
    assert not any(b["block"] in not_replayed for b in d["blocks"]), (d["blocks"], not_replayed)
    assert d["verdict"]["status"] != "explained", d["verdict"]
    assert "not replayed: controller, damper, plant" in d["verdict"]["reason"], d["verdict"]
    text = cli("diagnose", str(bag)).stdout
    print(text)
    assert "sensors: production" in text, text
    assert "closed loop not run" in text and "NaN" not in text, text
    # The full set, for contrast, is said to be full.
    full = tmp_path / "full"
    cli("make-measured", "--duration-s", "8", "--damper", "mrd", "--out", str(full))
    assert diagnose_json(full)["sensors"] == {"set": "full", "unmeasured": [], "not_replayed": []}
