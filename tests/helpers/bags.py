"""Reading the recorder's rosbag2 bags with third-party readers only (rosbags, and mcap
with mcap-ros2-support), the project's own CLI on them, and comparing messages field by
field with what an rclpy probe received.

Nothing here uses the project's own bag code (crates/dbw-bag): the point of these tests
is that other tools read what the recorder wrote."""

from __future__ import annotations

import struct
import subprocess
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from helpers.procs import BIN_DIR, ROOT

# The graph's topics and their ROS types (README, "The ROS 2 graph"), in the recorder's
# order within a step.
GRAPH_TYPES = {
    "/road_profile": "suspension_msgs/msg/RoadProfile",
    "/car_state": "suspension_msgs/msg/CarState",
    "/damper_stroke": "suspension_msgs/msg/DamperStroke",
    "/damper_command": "suspension_msgs/msg/DamperCommand",
    "/damper_state": "suspension_msgs/msg/DamperState",
    "/clock": "rosgraph_msgs/msg/Clock",
}
DATA_TOPICS = ("/road_profile", "/car_state", "/damper_stroke", "/damper_command", "/damper_state")
# What a measured run holds (make-measured's bags): every topic but the plant's stroke
# channel to the damper, which no sensor gives.
MEASURED_TYPES = {t: ty for t, ty in GRAPH_TYPES.items() if t != "/damper_stroke"}
MSG_DIR = ROOT / "msgs" / "msg"


def metadata(bag: Path) -> dict:
    """`metadata.yaml`'s `rosbag2_bagfile_information`."""
    with open(Path(bag) / "metadata.yaml") as f:
        return yaml.safe_load(f)["rosbag2_bagfile_information"]


def storage_file(bag: Path) -> Path:
    """The bag's MCAP file (rosbag2's naming: `<dir name>_0.mcap`)."""
    return Path(bag) / f"{Path(bag).name}_0.mcap"


@dataclass
class BagMessage:
    topic: str
    log_time_ns: int
    raw: bytes
    msg: object = None  # decoded by the reader that produced it
    publish_time_ns: int | None = None


@dataclass
class RosbagsView:
    """What rosbags.highlevel.AnyReader sees in a bag."""

    connections: dict[str, dict] = field(default_factory=dict)  # topic -> {msgtype, msgcount, qos}
    messages: dict[str, list[BagMessage]] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)


def read_with_rosbags(bag: Path) -> RosbagsView:
    """Every message of `bag`, decoded by rosbags with the type definitions stored in the
    bag itself (an empty type store: nothing of the project's types is known to rosbags
    beforehand)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    view = RosbagsView()
    with AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY)) as reader:
        for c in reader.connections:
            view.connections[c.topic] = {
                "msgtype": c.msgtype,
                "msgcount": c.msgcount,
                "qos": list(getattr(c.ext, "offered_qos_profiles", []) or []),
                "serialization_format": getattr(c.ext, "serialization_format", None),
            }
            view.messages.setdefault(c.topic, [])
        for c, timestamp, raw in reader.messages():
            try:
                decoded = reader.deserialize(raw, c.msgtype)
            except Exception as e:  # noqa: BLE001 - reported by the test
                view.errors.append(f"{c.topic} at {timestamp}: {e!r}")
                decoded = None
            view.messages[c.topic].append(BagMessage(c.topic, timestamp, bytes(raw), decoded))
    return view


@dataclass
class McapView:
    """What the mcap library (raw records) and mcap-ros2-support (decoded) see."""

    header: object = None
    summary: object = None
    schemas: dict[str, object] = field(default_factory=dict)  # type name -> Schema
    channels: dict[str, object] = field(default_factory=dict)  # topic -> Channel
    channel_schema: dict[str, str] = field(default_factory=dict)  # topic -> type name
    raw: dict[str, list[BagMessage]] = field(default_factory=dict)  # file order
    decoded: dict[str, list[BagMessage]] = field(default_factory=dict)  # mcap_ros2
    metadata_records: list = field(default_factory=list)
    errors: list[str] = field(default_factory=list)


def read_with_mcap(path: Path) -> McapView:
    """The MCAP file read twice: its records with `mcap` (in file order), and its messages
    decoded by `mcap_ros2.reader.read_ros2_messages` from the schemas it holds."""
    from mcap.reader import make_reader

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DeprecationWarning)
        from mcap_ros2.reader import read_ros2_messages

    view = McapView()
    with open(path, "rb") as f:
        reader = make_reader(f)
        view.header = reader.get_header()
        view.summary = reader.get_summary()
        for s in view.summary.schemas.values():
            view.schemas[s.name] = s
        for ch in view.summary.channels.values():
            view.channels[ch.topic] = ch
            view.channel_schema[ch.topic] = view.summary.schemas[ch.schema_id].name
            view.raw.setdefault(ch.topic, [])
        for _schema, channel, message in reader.iter_messages(log_time_order=False):
            view.raw[channel.topic].append(
                BagMessage(channel.topic, message.log_time, bytes(message.data),
                           publish_time_ns=message.publish_time))
        view.metadata_records = list(reader.iter_metadata())
    try:
        for m in read_ros2_messages(str(path), log_time_order=False):
            view.decoded.setdefault(m.channel.topic, []).append(
                BagMessage(m.channel.topic, m.log_time_ns, b"", m.ros_msg, m.publish_time_ns))
    except Exception as e:  # noqa: BLE001 - reported by the test
        view.errors.append(repr(e))
    return view


def top_level_definition(schema_text: str) -> str:
    """The part of a `ros2msg` schema before the first nested `MSG:` block."""
    return schema_text.split("\n" + "=" * 80 + "\n")[0]


def nested_definitions(schema_text: str) -> dict[str, str]:
    """{type: definition} of the nested `MSG: pkg/Name` blocks of a `ros2msg` schema."""
    out = {}
    for block in schema_text.split("=" * 80 + "\n")[1:]:
        first, _, rest = block.partition("\n")
        assert first.startswith("MSG: "), f"nested block without 'MSG:' line: {first!r}"
        out[first[len("MSG: "):].strip()] = rest
    return out


def definition_lines(text: str) -> list[str]:
    """The non-comment, non-blank lines of a .msg definition, whitespace-normalised."""
    lines = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if line:
            lines.append(" ".join(line.split()))
    return lines


# -- field-by-field comparison ----------------------------------------------------------


def _leaf(v):
    """A comparable form of a leaf value: floats by their bits (NaN == NaN of the same
    bits, -0.0 != 0.0), the rest as they are."""
    if isinstance(v, float):
        return ("f64", struct.pack("<d", v))
    if isinstance(v, bool):
        return ("bool", v)
    if isinstance(v, int):
        return ("int", int(v))
    return (type(v).__name__, v)


def fields_of(rclpy_msg, prefix: str = "") -> list[tuple[str, object]]:
    """(dotted path, leaf) for every field of an rclpy message, recursively."""
    out = []
    for name in rclpy_msg.get_fields_and_field_types():
        v = getattr(rclpy_msg, name)
        path = f"{prefix}{name}"
        if hasattr(v, "get_fields_and_field_types"):
            out += fields_of(v, path + ".")
        else:
            out.append((path, _leaf(v)))
    return out


def fields_like(paths: list[str], other) -> list[tuple[str, object]]:
    """The same dotted paths read from another reader's decoded object."""
    out = []
    for path in paths:
        v = other
        try:
            for part in path.split("."):
                v = getattr(v, part)
        except AttributeError:
            out.append((path, ("missing", None)))
            continue
        out.append((path, _leaf(v)))
    return out


def field_differences(reference, other) -> list[str]:
    """Fields where `other` (a rosbags or mcap_ros2 object) differs from the rclpy
    message `reference`: empty when every field is equal (bit for bit for floats)."""
    ref = fields_of(reference)
    got = fields_like([p for p, _ in ref], other)
    diffs = []
    for (path, a), (_, b) in zip(ref, got):
        if a != b:
            diffs.append(f"{path}: probe {_show(a)} vs bag {_show(b)}")
    return diffs


def _show(leaf):
    kind, v = leaf
    if kind == "f64":
        return repr(struct.unpack("<d", v)[0])
    return repr(v)


def stamp_ns_of(obj) -> int:
    """header.stamp (data topics) or clock (/clock) of any reader's object, in ns."""
    t = obj.header.stamp if hasattr(obj, "header") else obj.clock
    return t.sec * 1_000_000_000 + t.nanosec


def first_gap(steps: list[int]) -> str | None:
    """None when `steps` is 0, 1, ..., len-1; else where it first departs from that."""
    for i, s in enumerate(steps):
        if s != i:
            return f"index {i} holds step {s}"
    return None


# -- the project's CLI ------------------------------------------------------------------


def damp_by_wire(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN_DIR / "damp-by-wire"), *args], cwd=str(ROOT),
                          capture_output=True, text=True, timeout=timeout_s,
                          stdin=subprocess.DEVNULL)


# The parameter files the physics nodes read (graph-report loads the same scenario from
# them); graph.yaml, recorder.yaml and player.yaml are not scenario files.
SCENARIO_FILES = ("simulation.yaml", "quarter_car.yaml", "road_generator.yaml", "damper.yaml",
                  "controller.yaml")


def frozen_params(dest: Path) -> list[str]:
    """`--params FILE ...` arguments with a copy of the project's scenario parameter files
    taken now. Tests that compare two runs pass them to both, so that an edit of
    params/*.yaml between the runs (another engineer at work) cannot make them differ:
    files given with --params are read after the project's and these hold every key."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    args = []
    for name in SCENARIO_FILES:
        copy = dest / name
        copy.write_bytes((ROOT / "params" / name).read_bytes())
        args += ["--params", str(copy)]
    return args
