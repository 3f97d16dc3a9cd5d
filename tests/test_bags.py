"""Recording and replay (README "Recording and replay"): the recorder's rosbag2 bags read by
third-party readers and compared with what the graph published, `damp-by-wire bag-info`
and `bag-recover`, byte-for-byte determinism, SIGINT and SIGKILL of the recorder, an
unwritable directory and a full disk, and the player in place of a node.

The bag readers are rosbags (AnyReader, with an empty type store: the custom
suspension_msgs types come from the schemas stored in the MCAP) and mcap with
mcap-ros2-support; nothing of the project's own bag code (crates/dbw-bag) reads the bags
here, except where the test is about the project's CLI."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time
import uuid
from pathlib import Path

import pytest
import yaml

from helpers.bags import (
    DATA_TOPICS,
    GRAPH_TYPES,
    MSG_DIR,
    damp_by_wire,
    definition_lines,
    field_differences,
    first_gap,
    frozen_params,
    metadata,
    nested_definitions,
    read_with_mcap,
    read_with_rosbags,
    stamp_ns_of,
    storage_file,
    top_level_definition,
)
from helpers.params import value
from helpers.procs import STOPPED_BY_SIGNAL, ProcessHandle, finished_line, is_alive
from helpers.rosprobe import MatchedBefore, Recorder, best_effort_qos

H = 0.001
INDICES = ("comfort_ms2", "road_holding_mm", "travel_mm", "power_w")
TOPIC_ORDER = ("/road_profile", "/car_state", "/damper_stroke", "/damper_command", "/damper_state", "/clock")
MCAP_MAGIC = b"\x89MCAP0\r\n"


def _h() -> float:
    h = value("simulation.yaml", "/**", "control_period_s")
    assert h == H, f"control_period_s is {h}; these tests assume {H}"
    return h


def _data_qos_expected() -> dict:
    """The data topics' QoS (README "The lockstep protocol": reliable, volatile,
    KEEP_LAST 10000) in rosbag2's metadata form."""
    return {"history": "keep_last", "depth": 10000, "reliability": "reliable",
            "durability": "volatile"}


def _steps(msgs) -> list[int]:
    return [m.msg.step for m in msgs]


def _latest_clock_step(rec: Recorder) -> int | None:
    """The step of the last /clock sample the probe has (None before the first)."""
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    box = rec.raw["/clock"]
    if not box:
        return None
    c = deserialize_message(box[-1], Clock).clock
    return round((c.sec * 1_000_000_000 + c.nanosec) / (H * 1e9))


def _step_seen(rec: Recorder) -> int:
    """The latest step the probe knows the plant reached: its last car state (a reliable
    observer's: it has every one, from step 0, whenever discovery ends) or its latest
    /clock tick (best effort, KEEP_LAST 1: nearer the plant's present when it arrives,
    which a busy machine's late discovery may prevent); -1 before either."""
    return max(len(rec.raw["/car_state"]) - 1, _latest_clock_step(rec) or -1)


def _progress_probe(ros, name: str) -> Recorder:
    """A probe of the plant's progress: a reliable observer of the five data topics (run
    with graph.observers:=2 beside the recorder, so that every publisher waits for it) and
    a best-effort /clock reader."""
    from rosgraph_msgs.msg import Clock
    from suspension_msgs.msg import CarState, DamperCommand, DamperState, DamperStroke, RoadProfile

    rec = Recorder(ros.node(name))
    for t, ty in (("/road_profile", RoadProfile), ("/car_state", CarState),
                  ("/damper_stroke", DamperStroke), ("/damper_command", DamperCommand),
                  ("/damper_state", DamperState)):
        rec.subscribe(t, ty)
    rec.subscribe("/clock", Clock, best_effort_qos(depth=1))
    ros.start_spinning()
    return rec


def _wait_for_step(rec: Recorder, run, step: int) -> int:
    """Waits until the probe knows the plant reached `step` (the launcher must stay up
    meanwhile: the wait ends when it exits); returns the latest step seen."""
    ok = run.wait_for(lambda: _step_seen(rec) >= step)
    latest = _step_seen(rec)
    assert run.popen.poll() is None, "the launcher ended early:\n" + run.diagnostics()
    assert ok and latest >= step, (
        f"the probe saw the plant reach step {latest}, not {step}:\n" + run.diagnostics())
    return latest


def _recorder_log(run) -> str:
    p = run.run_dir / "recorder.log"
    return p.read_text(errors="replace") if p.exists() else ""


# ---------------------------------------------------------------------------------------
# 1. Third-party readers: every topic, every message, equal to what the graph published.
# ---------------------------------------------------------------------------------------


def test_bag_read_by_rosbags_and_mcap_equals_what_the_graph_published(ros, launch, tmp_path):
    from rosgraph_msgs.msg import Clock
    from suspension_msgs.msg import CarState, DamperCommand, DamperState, DamperStroke, RoadProfile

    h = _h()
    duration_s, seed = 5, 4
    n = round(duration_s / h)
    types = {"/road_profile": RoadProfile, "/car_state": CarState, "/damper_stroke": DamperStroke,
             "/damper_command": DamperCommand, "/damper_state": DamperState}

    # The probe subscribes before the launcher starts: with graph.observers:=2 every
    # publisher waits for it and for the recorder.
    probe = ros.node("bag_probe")
    rec = Recorder(probe)
    for t, ty in types.items():
        rec.subscribe(t, ty)
    rec.subscribe("/clock", Clock, best_effort_qos(depth=20_000))
    ros.start_spinning()

    bag = tmp_path / "bag"
    t0 = time.monotonic()
    run = launch(["--duration-s", str(duration_s), "--seed", str(seed), "--record", str(bag),
                  "--json", "--set", "graph.observers:=2"])
    clock_early = MatchedBefore(rec.subscriptions["/clock"], lambda: "graph matched" in run.log("quarter_car"))
    rc = run.wait()
    clock_matched_before_step_0 = clock_early.stop()
    wall = time.monotonic() - t0
    rec.drain(expect={t: n for t in types})
    print(f"launcher exit {rc} after {wall:.1f} s; probe counts {rec.counts()}")
    assert not ros.spin_errors, ros.spin_errors
    assert rc == 0, run.diagnostics()
    out = json.loads(run.stdout())
    assert out["steps"] == n and out["seed"] == seed

    # sim.sh gives every node `-p graph.observers:=1` for --record, then the user's --set
    # (later -p wins): the plant must have waited for its reader of each topic (the
    # controller of car_state, the damper of damper_stroke) + 2 observers.
    plant_log = run.log("quarter_car")
    assert f"waiting for {1 + 2} readers of /car_state and {1 + 2} of /damper_stroke" in plant_log, (
        "--set graph.observers:=2 after --record did not reach the plant:\n" + plant_log)
    assert f"{n * 5 + n} messages" in _recorder_log(run) and "0 missing" in _recorder_log(run), \
        _recorder_log(run)

    # The probe has every data message of the run.
    for t in types:
        msgs = rec.messages(t)
        assert len(msgs) == n, f"probe: {t} has {len(msgs)} messages, expected {n}"
        assert [m.step for m in msgs] == list(range(n)), f"probe: {t} steps not 0..{n - 1}"

    # --- metadata.yaml -----------------------------------------------------------------
    meta = metadata(bag)
    mcap_file = storage_file(bag)
    assert meta["version"] == 9
    assert meta["storage_identifier"] == "mcap"
    assert meta["relative_file_paths"] == [mcap_file.name]
    by_topic = {t["topic_metadata"]["name"]: t for t in meta["topics_with_message_count"]}
    assert set(by_topic) == set(GRAPH_TYPES), f"topics in metadata.yaml: {sorted(by_topic)}"
    for t, ty in GRAPH_TYPES.items():
        tm = by_topic[t]["topic_metadata"]
        assert tm["type"] == ty, f"{t}: type {tm['type']}"
        assert tm["serialization_format"] == "cdr"
        assert by_topic[t]["message_count"] == n, f"{t}: {by_topic[t]['message_count']} in metadata"
        assert tm["offered_qos_profiles"], f"{t}: no offered_qos_profiles in metadata.yaml"
    for t in DATA_TOPICS:
        q = by_topic[t]["topic_metadata"]["offered_qos_profiles"]
        assert len(q) == 1 and {k: q[0][k] for k in _data_qos_expected()} == _data_qos_expected(), \
            f"{t}: offered QoS {q}"
    total = 6 * n
    assert meta["message_count"] == total
    assert sum(t["message_count"] for t in meta["topics_with_message_count"]) == total
    assert meta["starting_time"]["nanoseconds_since_epoch"] == 0
    assert meta["duration"]["nanoseconds"] == (n - 1) * 1_000_000
    assert [f["path"] for f in meta["files"]] == [mcap_file.name]
    assert meta["files"][0]["message_count"] == total

    # --- the MCAP file, with mcap and mcap-ros2-support -----------------------------------
    mv = read_with_mcap(mcap_file)
    assert not mv.errors, f"mcap_ros2 could not decode the file: {mv.errors}"
    assert mv.header.profile == "ros2"
    assert set(mv.channels) == set(GRAPH_TYPES)
    assert mv.summary.statistics.message_count == total
    for t, ty in GRAPH_TYPES.items():
        ch = mv.channels[t]
        assert ch.message_encoding == "cdr", f"{t}: message encoding {ch.message_encoding}"
        assert mv.channel_schema[t] == ty, f"{t}: schema {mv.channel_schema[t]}"
        assert mv.summary.statistics.channel_message_counts[ch.id] == n
        # The channel's QoS (rosbag2 keeps it as YAML text) is metadata.yaml's.
        assert "offered_qos_profiles" in ch.metadata, f"{t}: channel metadata {ch.metadata}"
        assert yaml.safe_load(ch.metadata["offered_qos_profiles"]) == \
            by_topic[t]["topic_metadata"]["offered_qos_profiles"], t
    for ty, schema in mv.schemas.items():
        assert schema.encoding == "ros2msg", f"{ty}: schema encoding {schema.encoding}"
        text = schema.data.decode()
        nested = nested_definitions(text)
        assert "builtin_interfaces/Time" in nested, f"{ty}: no nested builtin_interfaces/Time"
        assert definition_lines(nested["builtin_interfaces/Time"]) == ["int32 sec", "uint32 nanosec"]
        if ty.startswith("suspension_msgs/"):
            # The project's own definition, then every type it uses.
            msg_file = MSG_DIR / f"{ty.rsplit('/', 1)[1]}.msg"
            assert definition_lines(top_level_definition(text)) == \
                definition_lines(msg_file.read_text()), f"{ty}: top-level definition != {msg_file}"
            assert "std_msgs/Header" in nested, f"{ty}: no nested std_msgs/Header"
            assert definition_lines(nested["std_msgs/Header"]) == \
                ["builtin_interfaces/Time stamp", "string frame_id"]
        else:
            assert definition_lines(top_level_definition(text)) == ["builtin_interfaces/Time clock"]
    # rosbag2 also keeps its metadata inside the MCAP file.
    rb = [m for m in mv.metadata_records if m.name == "rosbag2"]
    assert len(rb) == 1, [m.name for m in mv.metadata_records]
    assert yaml.safe_load(rb[0].metadata["serialized_metadata"]) == meta

    # --- rosbags ----------------------------------------------------------------------
    rv = read_with_rosbags(bag)
    assert not rv.errors, f"rosbags could not decode: {rv.errors[:5]}"
    assert {t: c["msgtype"] for t, c in rv.connections.items()} == GRAPH_TYPES
    for t in GRAPH_TYPES:
        assert rv.connections[t]["msgcount"] == n
        assert rv.connections[t]["serialization_format"] == "cdr"
        assert len(rv.connections[t]["qos"]) == 1, f"{t}: rosbags sees QoS {rv.connections[t]['qos']}"
        assert len(rv.messages[t]) == n, f"rosbags: {t} has {len(rv.messages[t])} messages"
        assert len(mv.raw[t]) == n and len(mv.decoded[t]) == n

    # --- every data message, equal to the probe's of the same step -------------------------
    for t in DATA_TOPICS:
        probe_msgs = rec.messages(t)
        probe_raw = rec.raw[t]
        rb_msgs, raw_msgs, m2_msgs = rv.messages[t], mv.raw[t], mv.decoded[t]
        assert first_gap(_steps(rb_msgs)) is None, f"rosbags {t}: {first_gap(_steps(rb_msgs))}"
        assert first_gap(_steps(m2_msgs)) is None, f"mcap_ros2 {t}: {first_gap(_steps(m2_msgs))}"
        bad_fields, bad_bytes, bad_times = [], [], []
        for k in range(n):
            for reader, m in (("rosbags", rb_msgs[k]), ("mcap_ros2", m2_msgs[k])):
                diffs = field_differences(probe_msgs[k], m.msg)
                if diffs:
                    bad_fields.append((reader, k, diffs[:3]))
            if not (probe_raw[k] == rb_msgs[k].raw == raw_msgs[k].raw):
                bad_bytes.append((k, probe_raw[k][:12].hex(), rb_msgs[k].raw[:12].hex(),
                                  len(probe_raw[k]), len(rb_msgs[k].raw)))
            ns = k * 1_000_000
            times = (rb_msgs[k].log_time_ns, raw_msgs[k].log_time_ns, raw_msgs[k].publish_time_ns,
                     m2_msgs[k].log_time_ns, stamp_ns_of(m2_msgs[k].msg))
            if any(x != ns for x in times):
                bad_times.append((k, times))
        assert not bad_fields, f"{t}: decoded fields differ from the probe's: {bad_fields[:5]}"
        assert not bad_bytes, f"{t}: bag bytes != probe's CDR bytes (step, probe, bag): {bad_bytes[:5]}"
        assert not bad_times, f"{t}: log/publish time or stamp != step*1 ms: {bad_times[:5]}"

    # --- file order: sim time, then the topics in a fixed order within a step -------------
    order = sorted(((m.log_time_ns, TOPIC_ORDER.index(t)) for t in mv.raw for m in mv.raw[t]))
    file_order = []
    with open(mcap_file, "rb") as f:
        from mcap.reader import make_reader

        for _s, ch, msg in make_reader(f).iter_messages(log_time_order=False):
            file_order.append((msg.log_time, TOPIC_ORDER.index(ch.topic)))
    assert file_order == order, "messages are not in (sim time, topic) order in the file"
    print(f"bag {mcap_file.stat().st_size} bytes, {mv.summary.statistics.chunk_count} chunks; "
          f"probe /clock {len(rec.raw['/clock'])} of {n}, bag /clock {len(rv.messages['/clock'])}")

    # --- /clock: every sample in the bag; the probe's (best effort) are among them ---------
    # Checked last: the recorder takes /clock best effort, KEEP_LAST 1 (see the report),
    # and the bag must still hold every sample for "the same bag, byte for byte".
    bag_clock = rv.messages["/clock"]
    clock_steps = [stamp_ns_of(m.msg) / 1e6 for m in bag_clock]
    missing = sorted(set(range(n)) - set(round(x) for x in clock_steps))
    assert clock_steps == list(range(n)), (
        f"the bag's /clock is not t_0 .. t_N-1: {len(bag_clock)} samples, missing steps "
        f"{missing[:10]} (the recorder's log: {_recorder_log(run).splitlines()[-1]})")
    assert all(m.log_time_ns == stamp_ns_of(m.msg) for m in bag_clock)
    by_stamp = {stamp_ns_of(m.msg): m for m in bag_clock}
    m2_clock = {stamp_ns_of(m.msg): m for m in mv.decoded["/clock"]}
    probe_clock = rec.messages("/clock")
    # Best effort promises the probe nothing (it was seen to get 83-89 % of the samples
    # while the machine was busy, and none when its discovery of the plant's writer came
    # after step 0); the bag's 5000 are what the recorder promises. Every sample the probe
    # did get must be in the bag, byte for byte; a probe whose reader had matched the
    # plant's writer before step 0 was sent every tick and must have some.
    print(f"the probe's /clock reader matched the plant's writer before step 0: {clock_matched_before_step_0}")
    if clock_matched_before_step_0:
        assert probe_clock, "the probe got no /clock sample at all, although it matched before step 0"
    for raw, m in zip(rec.raw["/clock"], probe_clock):
        s = stamp_ns_of(m)
        assert s in by_stamp, f"/clock {s} ns seen by the probe is not in the bag"
        assert raw == by_stamp[s].raw, f"/clock {s}: bytes differ"
        assert not field_differences(m, by_stamp[s].msg) and not field_differences(m, m2_clock[s].msg)


def test_bag_clock_qos_is_what_the_plant_offers(launch, tmp_path):
    """Each channel carries the publishers' QoS (README: "the publishers' QoS in each
    channel's metadata"). /clock is published best effort, KEEP_LAST 100, volatile (README
    "The lockstep protocol"; runtime.rs clock_writer_qos: the depth keeps RustDDS from
    dropping unsent ticks): a player of this bag (ros2 bag play uses
    offered_qos_profiles) must offer /clock best effort too."""
    bag = tmp_path / "bag"
    run = launch(["--duration-s", "1", "--record", str(bag), "--json"])
    rc = run.wait()
    assert rc == 0, run.diagnostics()
    by_topic = {t["topic_metadata"]["name"]: t["topic_metadata"]
                for t in metadata(bag)["topics_with_message_count"]}
    q = by_topic["/clock"]["offered_qos_profiles"]
    print("/clock offered_qos_profiles in metadata.yaml:", q)
    assert len(q) == 1
    got = {k: q[0][k] for k in ("history", "depth", "reliability", "durability")}
    assert got == {"history": "keep_last", "depth": 100, "reliability": "best_effort",
                   "durability": "volatile"}, (
        f"/clock is published best effort, keep last 100, but the bag says {got}")
    ch = read_with_mcap(storage_file(bag)).channels["/clock"]
    assert yaml.safe_load(ch.metadata["offered_qos_profiles"])[0]["reliability"] == "best_effort"


# ---------------------------------------------------------------------------------------
# 2. bag-info.
# ---------------------------------------------------------------------------------------


def test_bag_info_agrees_with_the_launcher_and_metadata(launch, tmp_path):
    h = _h()
    duration_s, seed = 4, 4
    n = round(duration_s / h)
    bag = tmp_path / "bag"
    run = launch(["--duration-s", str(duration_s), "--seed", str(seed), "--record", str(bag), "--json"])
    rc = run.wait()
    assert rc == 0, run.diagnostics()
    out = json.loads(run.stdout())

    r = damp_by_wire("bag-info", str(bag), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    print("launcher:", {k: out[k] for k in INDICES})
    print("bag-info:", {k: info[k] for k in INDICES})
    # The ISO 2631-1 measures too: bag-info runs the plant's Wk filter on the same samples.
    for k in (*INDICES, "comfort_wk_ms2", "vdv_m_s175"):
        assert info[k] == out[k], f"{k}: bag-info {info[k]!r} != launcher {out[k]!r}"
        assert info["indices"][k] == out[k], f"indices.{k}: {info['indices'][k]!r} != {out[k]!r}"
    assert info["indices"]["samples"] == out["samples"]

    meta = metadata(bag)
    assert info["topics"] == [
        {"name": t["topic_metadata"]["name"], "type": t["topic_metadata"]["type"],
         "count": t["message_count"]} for t in meta["topics_with_message_count"]]
    assert {t["name"]: t["type"] for t in info["topics"]} == GRAPH_TYPES
    assert all(t["count"] == n for t in info["topics"]), info["topics"]
    assert info["message_count"] == meta["message_count"] == 6 * n
    assert info["duration_s"] == meta["duration"]["nanoseconds"] * 1e-9
    assert meta["duration"]["nanoseconds"] == (n - 1) * 1_000_000
    assert info["custom_data"] == meta["custom_data"]
    assert float(info["custom_data"]["control_period_s"]) == h
    assert float(info["custom_data"]["duration_s"]) == duration_s


# ---------------------------------------------------------------------------------------
# 3. Determinism.
# ---------------------------------------------------------------------------------------


def test_realtime_recording_is_complete_and_ends_with_the_run(launch, tmp_path):
    """Regression: in real time the recorder counted the repeated and skipped steps of the
    command and damper states (they carry the step of the car state they answered) as lost
    messages, failed the run, and kept it alive 40 s after the plant ended. Now: every
    message of the run is in the bag, the launcher exits 0 and ends the recording with the
    run (its SIGTERM right after the plant's end: the recorder says it finished on a signal,
    not on its idle timeout of start_timeout_s + step_timeout_s, which was the 40 s), and
    bag-info's car indices equal the plant's (its power pairs damper states by stamp:
    close, not equal)."""
    h = _h()
    duration_s = 4
    n = round(duration_s / h)
    bag = tmp_path / "bag"
    t0 = time.monotonic()
    run = launch(["--mode", "realtime", "--duration-s", str(duration_s), "--record", str(bag), "--json"])
    rc = run.wait()
    wall = time.monotonic() - t0
    print(f"launcher exit {rc} after {wall:.1f} s")
    assert rc == 0, run.diagnostics()
    log = run.log("recorder")
    assert re.search(r"bag \S+ finished on a signal: .*; 0 missing", log), log[-2000:]
    assert "no message for" not in log, log[-2000:]
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in metadata(bag)["topics_with_message_count"]}
    print("bag counts:", counts)
    # The road and the plant publish once per tick; the controller and damper once per car
    # state and stroke that reached them (their best-effort readers may lose one under load).
    assert counts["/road_profile"] == n and counts["/car_state"] == n, counts
    assert counts["/damper_command"] > 0.9 * n and counts["/damper_state"] > 0.9 * n, counts
    out = json.loads(run.stdout())
    r = damp_by_wire("bag-info", str(bag), "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    for k in ("comfort_ms2", "road_holding_mm", "travel_mm"):
        assert info[k] == out[k], f"{k}: bag-info {info[k]!r} != launcher {out[k]!r}"
    assert abs(info["power_w"] - out["power_w"]) <= 0.05 * out["power_w"], (info, out)


def test_same_scenario_and_seed_give_the_same_bag_bytes(launch, tmp_path):
    """Two runs recorded into tmp/a/run and tmp/b/run (same basename, so the same storage
    file name): identical .mcap bytes and metadata.yaml."""
    args = ["--duration-s", "4", "--seed", "9", "--json", *frozen_params(tmp_path / "params")]
    bags = [tmp_path / "a" / "run", tmp_path / "b" / "run"]
    outs = []
    for i, bag in enumerate(bags):
        t0 = time.monotonic()
        run = launch([*args, "--record", str(bag)], name=f"launch-{i}")
        rc = run.wait()
        assert rc == 0, run.diagnostics()
        print(f"run {i}: {time.monotonic() - t0:.1f} s")
        outs.append(json.loads(run.stdout()))
    assert outs[0] == outs[1]
    files = [storage_file(b) for b in bags]
    data = [f.read_bytes() for f in files]
    print(f"sizes {[len(d) for d in data]}")
    if data[0] != data[1]:
        at = next((i for i, (x, y) in enumerate(zip(*data)) if x != y), min(map(len, data)))
        counts = [{t["topic_metadata"]["name"]: t["message_count"]
                   for t in metadata(b)["topics_with_message_count"]} for b in bags]
        clocks = [{round(stamp_ns_of(m.msg) / 1e6) for m in read_with_rosbags(b).messages["/clock"]}
                  for b in bags]
        pytest.fail(f"the .mcap files differ (sizes {[len(d) for d in data]}, first difference at "
                    f"byte {at}); counts {counts}; /clock steps only in a: "
                    f"{sorted(clocks[0] - clocks[1])[:10]}, only in b: {sorted(clocks[1] - clocks[0])[:10]}")
    assert (bags[0] / "metadata.yaml").read_bytes() == (bags[1] / "metadata.yaml").read_bytes()


# ---------------------------------------------------------------------------------------
# 4. Crash safety.
# ---------------------------------------------------------------------------------------


def _consecutive_data_topics(view, where: str) -> dict[str, int]:
    """{topic: count} for every data topic, asserting each holds steps 0..count-1."""
    counts = {}
    for t in DATA_TOPICS:
        assert t in view.messages, f"{where}: no {t}"
        steps = _steps(view.messages[t])
        gap = first_gap(steps)
        assert gap is None, f"{where}: {t} not consecutive from step 0 ({gap})"
        counts[t] = len(steps)
    return counts


def test_sigint_to_the_recorder_finishes_the_bag(ros, launch, tmp_path):
    rec = _progress_probe(ros, "sigint_probe")
    bag = tmp_path / "bag"
    run = launch(["--duration-s", "60", "--seed", "2", "--record", str(bag), "--set", "graph.observers:=2"])
    k_before = _wait_for_step(rec, run, 2000)
    pid = run.pids()["recorder"]
    recorder = ProcessHandle("recorder", pid)
    try:
        assert recorder.signal(signal.SIGINT)
        t0 = time.monotonic()
        exited = run.wait_for(recorder.exited)
    finally:
        recorder.close()
    print(f"recorder exited {time.monotonic() - t0:.2f} s after SIGINT at probe step {k_before}")
    log = _recorder_log(run)
    assert exited, "the recorder did not exit on SIGINT:\n" + run.diagnostics()
    assert "finished on a signal" in log, log
    # On the SIGINT, in the middle of the run: the plant had not finished its steps (a
    # recorder that ignored the signal would be stopped by the launcher after the plant's
    # end, by a signal too).
    assert not finished_line("quarter_car", 60_000).search(run.log("quarter_car")), (
        "the plant finished its run before the recorder exited:\n" + run.diagnostics())

    assert (bag / "metadata.yaml").exists(), "no metadata.yaml after SIGINT"
    data = storage_file(bag).read_bytes()
    assert data.startswith(MCAP_MAGIC) and data.endswith(MCAP_MAGIC), "the MCAP file is not finished"
    mv = read_with_mcap(storage_file(bag))
    assert mv.summary is not None and not mv.errors
    rv = read_with_rosbags(bag)
    assert not rv.errors, rv.errors[:5]
    counts = _consecutive_data_topics(rv, "after SIGINT")
    meta = metadata(bag)
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert meta_counts == {t: len(m) for t, m in rv.messages.items()}
    assert meta["message_count"] == sum(meta_counts.values())
    clocks = [stamp_ns_of(m.msg) for m in rv.messages["/clock"]]
    assert clocks and all(b > a for a, b in zip(clocks, clocks[1:]))
    # SIGINT writes everything the recorder holds: at least every chunk already flushed,
    # so no less than a SIGKILL keeps (see the next test).
    flush_steps = round(value("recorder.yaml", "recorder", "flush_period_s") / H)
    assert min(counts.values()) >= k_before - flush_steps, (counts, k_before)
    print(f"counts after SIGINT {meta_counts}; {len(data)} bytes")
    # A recorder stopped before the run ended leaves a valid but partial bag, and says so
    # with its exit status: the launcher stops the run and names it.
    rc = run.wait()
    assert rc is not None and rc != 0, f"the launcher exited {rc}:\n" + run.diagnostics()
    assert "node recorder" in run.stderr() and "stopped before the run ended" in log, run.stderr()


def test_sigkill_to_the_recorder_then_bag_recover(ros, launch, tmp_path):
    """SIGKILL after at least 3 s of sim of a 60 s run. The documented bound (README): a
    SIGKILL loses at most the last second of the run (1000 steps): one flush_period_s
    (0.5 s of sim) of what the recorder had written, plus what was in flight to it. The
    test's reference is the last step the probe had seen the plant reach before the kill
    (its last /clock tick or car state): the plant had reached at least that step, so the
    bag must hold every step below (that step - 1000) on every data topic. (At a 1 s flush
    period a run lost 1004 steps: the recorder lags the plant by the messages in flight.)"""
    flush_steps = round(value("recorder.yaml", "recorder", "flush_period_s") / H)
    assert flush_steps == 500
    bound_steps = round(1.0 / H)  # README: "under the last second of the run"
    rec = _progress_probe(ros, "sigkill_probe")
    bag = tmp_path / "bag"
    run = launch(["--duration-s", "60", "--seed", "3", "--record", str(bag), "--json",
                  "--set", "graph.observers:=2"])
    _wait_for_step(rec, run, 3000)
    pids = run.pids()
    pid = pids["recorder"]
    k_before = _step_seen(rec)
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    rc = run.wait()
    print(f"launcher exit {rc} {time.monotonic() - t0:.2f} s after the SIGKILL at probe step {k_before}")
    assert rc is not None and rc != 0, "the launcher did not fail after the recorder's SIGKILL"
    assert f"node recorder (pid {pid}) was killed by signal 9" in run.stderr(), run.stderr()
    left = [f"{name} (pid {p})" for name, p in run.pids().items() if is_alive(p)]
    assert not left, f"still alive after the launcher exited: {left}"
    plant_log = run.log("quarter_car")
    assert "finished" not in plant_log, "the plant ran to the end: the kill came too late"
    stopped = [line for line in plant_log.splitlines() if "stopped by a signal at step" in line]
    k_plant = int(stopped[-1].split("at step ", 1)[1].split(" ", 1)[0]) if stopped else None

    assert not (bag / "metadata.yaml").exists(), "metadata.yaml exists after a SIGKILL"
    mcap_file = storage_file(bag)
    damaged_size = mcap_file.stat().st_size
    assert damaged_size > 0

    r = damp_by_wire("bag-recover", str(bag))
    print(r.stdout.strip())
    assert r.returncode == 0, r.stderr
    assert (bag / "metadata.yaml").exists(), "bag-recover wrote no metadata.yaml"
    damaged = bag / f"{mcap_file.name}.damaged"
    assert damaged.exists() and damaged.stat().st_size == damaged_size, \
        f"the damaged file is not kept as {damaged.name}: {sorted(p.name for p in bag.iterdir())}"

    rv = read_with_rosbags(bag)
    assert not rv.errors, rv.errors[:5]
    counts = _consecutive_data_topics(rv, "after bag-recover")
    k = min(counts.values())
    meta = metadata(bag)
    meta_counts = {t["topic_metadata"]["name"]: t["message_count"] for t in meta["topics_with_message_count"]}
    assert meta_counts == {t: len(m) for t, m in rv.messages.items()}
    assert set(meta_counts) == set(GRAPH_TYPES)
    assert {t: c["msgtype"] for t, c in rv.connections.items()} == GRAPH_TYPES
    assert meta["custom_data"]["recovered"] == "true"
    mv = read_with_mcap(mcap_file)
    assert not mv.errors and mv.summary is not None
    print(f"K = {k} (per topic {counts}, /clock {meta_counts['/clock']}); probe step before "
          f"the kill {k_before}, plant stopped at {k_plant}; bound K >= {k_before - bound_steps}; "
          f"damaged {damaged_size} bytes, recovered {mcap_file.stat().st_size} bytes")
    assert k >= k_before - bound_steps, (
        f"the recovered bag holds steps 0..{k - 1}; the run had reached step {k_before} "
        f"before the kill, so more than the promised second ({bound_steps} steps) was lost")
    info = damp_by_wire("bag-info", str(bag), "--json")
    assert info.returncode == 0, info.stderr


# ---------------------------------------------------------------------------------------
# 5. Unwritable directory, full disk.
# ---------------------------------------------------------------------------------------

UNWRITABLE = {
    # A directory whose parent cannot be made (/proc takes no new entries).
    "parent-cannot-be-made": lambda tmp, tag: Path(f"/proc/dbw-no-such-{tag}") / f"dbw-test-bag-{tag}",
    # A directory that cannot be made in an existing parent.
    "dir-cannot-be-made": lambda tmp, tag: Path(f"/proc/dbw-test-bag-{tag}"),
    # A regular file where the bag directory should be.
    "file-in-place-of-dir": lambda tmp, tag: tmp / f"dbw-test-bag-{tag}",
}


@pytest.mark.parametrize("case", sorted(UNWRITABLE))
def test_unwritable_bag_directory_stops_the_graph_before_step_0(launch, tmp_path, case):
    tag = uuid.uuid4().hex[:10]
    path = UNWRITABLE[case](tmp_path, tag)
    if case == "file-in-place-of-dir":
        path.write_text("not a directory\n")
    # Where a bag would land if the launcher lost the parent directory (see the report).
    stray = Path("/") / path.name
    assert not stray.exists()
    run = None
    try:
        t0 = time.monotonic()
        run = launch(["--duration-s", "3", "--record", str(path), "--json"])
        rc = run.wait()
        wall = time.monotonic() - t0
        print(f"{case}: {path}: exit {rc} after {wall:.1f} s\n{run.stderr()[-1500:]}")
        assert not stray.exists(), (
            f"--record {path} recorded the run into {stray} (exit {rc}): the launcher "
            "replaced the parent it could not make by /")
        assert rc is not None and rc != 0, f"the launcher exited {rc}:\n" + run.diagnostics()
        # At once: on the refusal of the path, before any node's start timeout ran out
        # (a recorder that waited instead would have the others fail on it).
        assert not run.timed_out(), (
            f"nodes failed on their own timeouts, not at once: {run.timed_out()}\n" + run.diagnostics())
        err = run.stderr()
        # The launcher refuses a path it cannot make before it starts any node; the recorder
        # refuses one it cannot write.
        assert "recorder" in err or "--record" in err, err
        shown = str(path.parent) if case == "parent-cannot-be-made" else str(path)
        assert shown in err, f"the launcher's stderr does not name {shown}:\n{err}"
        plant_log = run.log("quarter_car")
        assert "graph matched" not in plant_log and "finished" not in plant_log, (
            "the plant got past step 0:\n" + plant_log)
        assert not (run.run_dir / "indices.json").exists()
    finally:
        # Only the path this test made up, and only if the run created it.
        if stray.exists() and stray.name.startswith("dbw-test-bag-"):
            if run is not None:
                run.stop()
            shutil.rmtree(stray)


def test_full_disk_stops_the_recorder_and_the_graph(launch, tmp_path):
    fs = tmp_path / "small-fs"
    fs.mkdir()
    size_kib = 300
    m = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size_kib}k", "tmpfs", str(fs)],
                       capture_output=True, text=True)
    if m.returncode != 0:
        pytest.skip(f"cannot mount a {size_kib} KiB tmpfs here: {m.stderr.strip()}")
    run = None
    try:
        bag = fs / "bag"
        t0 = time.monotonic()
        run = launch(["--duration-s", "30", "--seed", "5", "--record", str(bag), "--json"])
        rc = run.wait()
        wall = time.monotonic() - t0
        used = sum(p.stat().st_size for p in bag.iterdir()) if bag.exists() else 0
        print(f"exit {rc} after {wall:.1f} s; {used} bytes in the bag\n{run.stderr()[-1200:]}")
        assert rc is not None and rc != 0, "the launcher did not fail on a full disk:\n" + run.diagnostics()
        err = run.stderr()
        assert "node recorder" in err and "exited with status" in err, err
        assert str(bag) in _recorder_log(run), _recorder_log(run)
        # The graph was stopped on the recorder's failure, in the middle of the run: the plant
        # stopped on the launcher's signal before its last step, no node on a timeout.
        plant_log = run.log("quarter_car")
        assert "finished" not in plant_log, "the plant ran to the end"
        assert STOPPED_BY_SIGNAL.search(plant_log), plant_log[-1500:]
        assert not run.timed_out(), f"nodes failed on their own timeouts: {run.timed_out()}"
        assert not (bag / "metadata.yaml").exists()
        left = [f"{name} (pid {p})" for name, p in run.pids().items() if is_alive(p)]
        assert not left, f"still alive after the launcher exited: {left}"
    finally:
        if run is not None:
            left = run.stop()
            assert not left, left
        u = subprocess.run(["umount", str(fs)], capture_output=True, text=True)
        if u.returncode != 0:
            print(f"umount {fs}: {u.stderr.strip()}; unmounting lazily")
            subprocess.run(["umount", "-l", str(fs)], capture_output=True, text=True)
        if os.path.ismount(fs):
            raise RuntimeError(f"{fs} is still mounted")


# ---------------------------------------------------------------------------------------
# 6. Replay.
# ---------------------------------------------------------------------------------------

REPLAYS = {
    "road": ["--without", "road_generator", "--topics", "road_profile"],
    "commands": ["--without", "controller", "--topics", "damper_command"],
    # The player stands in for the plant: it plays what the plant publishes, the car state
    # for the controller and the stroke for the damper. The road generator goes too:
    # nothing would publish the /clock it paces on (with it, the run fails after
    # start_timeout_s). Seen to fail now and then with the controller's "no message for
    # step 0 on /car_state" when the player waited for too few readers;
    # test_player_standing_in_for_the_plant_... shows it every time.
    "car_state": ["--without", "quarter_car", "--without", "road_generator",
                  "--topics", "car_state,damper_stroke", "--set", "player.pace_topic:=damper_state"],
}


@pytest.mark.parametrize("what", list(REPLAYS))
def test_replay_in_place_of_a_node(launch, tmp_path, what):
    duration_s, seed = 4, 7
    base = ["--duration-s", str(duration_s), "--seed", str(seed), "--json",
            *frozen_params(tmp_path / "params")]
    bag = tmp_path / "bag"
    t0 = time.monotonic()
    run = launch([*base, "--record", str(bag)], name="record")
    assert run.wait() == 0, run.diagnostics()
    original = json.loads(run.stdout())
    t1 = time.monotonic()
    args = [*base, "--play", str(bag), *REPLAYS[what]]
    replay_bag = tmp_path / "replay-bag"
    if what == "car_state":
        # No plant: the damper's outputs are the result; record them.
        args += ["--record", str(replay_bag), "--record-topics", "damper_command,damper_state"]
    replay = launch(args, name="replay")
    rc = replay.wait()
    print(f"{what}: recording {t1 - t0:.1f} s, replay {time.monotonic() - t1:.1f} s, exit {rc}")
    assert rc == 0, replay.diagnostics() + "\n--- player.log ---\n" + replay.log("player")
    assert "played every message" in replay.log("player"), replay.log("player")
    if what != "car_state":
        out = json.loads(replay.stdout())
        for k in INDICES:
            assert out[k] == original[k], f"{k}: replay {out[k]!r} != original {original[k]!r}"
        assert out["steps"] == original["steps"] == round(duration_s / H)
        return
    a, b = read_with_rosbags(bag), read_with_rosbags(replay_bag)
    assert not a.errors and not b.errors
    n = round(duration_s / H)
    for t in ("/damper_command", "/damper_state"):
        assert len(b.messages[t]) == n, f"{t}: {len(b.messages[t])} in the replay's bag"
        diffs = [k for k in range(n) if a.messages[t][k].raw != b.messages[t][k].raw]
        assert not diffs, f"{t}: the replay differs from the original at steps {diffs[:10]}"


# ---------------------------------------------------------------------------------------
# Found while writing the above: the player's wait for readers, SIGTERM before step 0.
# ---------------------------------------------------------------------------------------


def _late_reader(domain: int, run, log_node: str, marker: str, topic: str, msg_type,
                 clock_first: bool = False) -> list[int]:
    """Waits for `marker` in `log_node`'s log, 2 s more, then subscribes to `topic` from a
    fresh rclpy Context and returns the steps it has when its first message came or the
    launcher exited, whichever was first (a publisher that waits for this reader sends it
    step 0 once it matches, however long discovery takes: within the start timeout, or
    the run fails; one that did not wait has run on without it). With `clock_first`, the
    node first publishes /clock for 1 s, as the plant creates its /clock publisher before
    its road_profile subscription (the road generator needs a /clock writer to start)."""
    from rosgraph_msgs.msg import Clock

    from helpers.rosprobe import Ros, deep_qos

    assert run.wait_for(lambda: marker in run.log(log_node)), run.diagnostics()
    time.sleep(2.0 if not clock_first else 1.0)
    assert run.popen.poll() is None, run.diagnostics()
    r = Ros(domain)
    try:
        got: list[int] = []
        node = r.node("late_reader")
        if clock_first:
            node.create_publisher(Clock, "/clock", best_effort_qos(depth=1))
            time.sleep(1.0)
        node.create_subscription(msg_type, topic, lambda m: got.append(m.step), deep_qos())
        r.start_spinning()
        t0 = time.monotonic()
        run.wait_for(lambda: bool(got))
        print(f"{topic}: first message after {time.monotonic() - t0:.2f} s" if got else
              f"{topic}: no message before the launcher exited ({time.monotonic() - t0:.2f} s)")
        return list(got)
    finally:
        r.close()


def test_player_standing_in_for_the_plant_waits_for_the_car_state_reader(launch, tmp_path, domain):
    """README "The lockstep protocol": before step 0 every publisher waits for its topic's
    readers, the plant for the controller on car_state and the damper on damper_stroke,
    and an outside node in one of these places must follow the same rules. The controller's place is taken by an
    rclpy reader of car_state that subscribes 2 s late (an outside controller that starts
    after the launcher, as `--without controller` allows).
    Control: with the plant, the late reader gets car_state from step 0 (the plant waits
    for it). The player standing in for the plant must do the same."""
    bag = tmp_path / "bag"
    run = launch(["--duration-s", "1", "--seed", "7", "--record", str(bag), "--json"], name="record")
    assert run.wait() == 0, run.diagnostics()

    plant = launch(["--duration-s", "1", "--seed", "7", "--without", "controller"], name="plant")
    from suspension_msgs.msg import CarState, RoadProfile

    with_plant = _late_reader(domain, plant, "quarter_car", "waiting for", "/car_state", CarState)
    assert plant.stop() == []
    print(f"with the plant: the late reader got {len(with_plant)} car states, first {with_plant[:3]}")
    assert with_plant and with_plant[0] == 0, (
        f"control case: the plant did not wait for the late reader ({with_plant[:3]})")

    replay = launch(["--duration-s", "1", "--play", str(bag), "--topics", "car_state,damper_stroke",
                     "--set", "player.pace_topic:=damper_state", "--without", "quarter_car",
                     "--without", "road_generator", "--without", "controller"], name="replay")
    with_player = _late_reader(domain, replay, "player", "playing /car_state", "/car_state", CarState)
    print(f"with the player: the late reader got {len(with_player)} car states, first {with_player[:3]}")
    assert with_player, ("the late reader of car_state got nothing: the player published "
                         "car_state before its reader existed")
    assert with_player[0] == 0, f"the late reader's first car_state is step {with_player[0]}"


def test_player_subscriptions_do_not_count_as_readers_of_the_road(launch, tmp_path, domain):
    """The player subscribes to /clock, car_state, damper_command, damper_state and
    road_profile whatever it plays and paces on (player_node.rs, before its
    wait_for_readers), and the graph's publishers count these subscriptions as readers.
    Playing commands in place of the controller, with the plant's place taken by an rclpy
    node that publishes /clock and subscribes to road_profile 1 s later (the plant's own
    order): the road generator must wait for that reader (its one reader, README "The
    lockstep protocol") and so deliver road_profile from step 0.
    Control: the same without the player: the late reader gets steps 0.. .
    Seen in a run: `--without controller --play BAG --topics damper_command --record DIR`
    failed once in five with the recorder's "LOST MESSAGES on /road_profile: expected step
    0, received step 100": the road generator had counted the player and the plant as its
    1 + 1 readers and started before the recorder matched."""
    from suspension_msgs.msg import RoadProfile

    bag = tmp_path / "bag"
    run = launch(["--duration-s", "1", "--seed", "7", "--record", str(bag), "--json"], name="record")
    assert run.wait() == 0, run.diagnostics()
    common = ["--duration-s", "1", "--without", "quarter_car", "--without", "controller"]

    control = launch(common, name="control")
    without_player = _late_reader(domain, control, "road_generator", "waiting for readers",
                                  "/road_profile", RoadProfile, clock_first=True)
    assert control.stop() == []
    print(f"without the player: the late reader got {len(without_player)} samples, first "
          f"{without_player[:3]}")
    assert without_player and without_player[0] == 0, (
        f"control case: the road generator did not wait for the late reader ({without_player[:3]})")

    replay = launch([*common, "--play", str(bag), "--topics", "damper_command"], name="replay")
    with_player = _late_reader(domain, replay, "player", "playing /damper_command",
                               "/road_profile", RoadProfile, clock_first=True)
    print(f"with the player: the late reader got {len(with_player)} samples, first {with_player[:3]}")
    assert with_player, ("the late reader of road_profile got nothing: the road generator "
                         "started before the plant's place had a reader (it counted the player)")
    assert with_player[0] == 0, f"the late reader's first road sample is step {with_player[0]}"


def test_nodes_stop_on_sigterm_while_waiting_for_the_graph(launch, tmp_path):
    """When the recorder fails before step 0 the launcher stops the other nodes with
    SIGTERM (sim.sh kill_all: "the nodes finish their current step and exit"; lockstep.rs
    Shutdown: SIGINT and SIGTERM stop cleanly), and SIGKILLs what is still there 5 s later
    (sim.sh reap_all). The nodes are then waiting for their readers and writers: they must
    still exit on SIGTERM, not need the SIGKILL: each says in its log that it stopped on
    the signal (a node SIGKILLed says nothing), none failed on its start timeout."""
    path = Path(f"/proc/dbw-test-bag-{uuid.uuid4().hex[:10]}")
    run = launch(["--duration-s", "3", "--record", str(path)])
    assert run.wait_for(lambda: "recorder" in run.pids()), run.diagnostics()
    pids = run.pids()
    assert run.wait_for(lambda: not is_alive(pids["recorder"])), run.diagnostics()
    t_fail = time.monotonic()
    others = {n: p for n, p in pids.items() if n != "recorder"}
    rc = run.wait()
    wall = time.monotonic() - t_fail
    # bash reports a job lost to SIGKILL: "sim.sh: line N: PID Killed ...".
    by_pid = {str(p): n for n, p in pids.items()}
    killed = sorted(by_pid.get(line.split(":")[2].split()[0], "?") for line in run.stderr().splitlines()
                    if "sim.sh: line" in line and " Killed " in line)
    print(f"launcher exit {rc} {wall:.1f} s after the recorder failed; reported Killed: {killed}")
    assert rc == 1, run.diagnostics()
    assert not run.timed_out(), f"nodes failed on their own timeouts: {run.timed_out()}\n" + run.diagnostics()
    slow = sorted(n for n in others if not STOPPED_BY_SIGNAL.search(run.log(n)))
    assert not slow, (f"{slow} did not stop on the launcher's SIGTERM (they were SIGKILLed after "
                      f"the grace period; the launcher exited {wall:.1f} s after the failure):\n"
                      + run.diagnostics())
