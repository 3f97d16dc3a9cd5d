"""The plotting layouts in layouts/: `foxglove-suspension.json` (Foxglove, "Import layout")
and `plotjuggler-suspension.xml` (PlotJuggler, "Load layout").

Checked here:
- both files parse and have the structure their tool reads back: Foxglove's configById
  and the mosaic tree over exactly those panels, the Plot and Raw Messages config keys;
  PlotJuggler's tabbed_widget/Tab/Container/DockSplitter/DockArea/plot tree, with each
  splitter's `count` and `sizes` matching its children (PlotJuggler's restoreSplitter
  indexes `sizes` by `count` and the children by position);
- every topic named is one of the graph's (GraphTopic in crates/dbw-msgs/src/topics.rs)
  and every field path resolves, in that tool's path syntax, to a numeric field of the
  message definitions (msgs/msg/*.msg for suspension_msgs, the ROS environment's
  share/<pkg>/msg/*.msg for std_msgs and builtin_interfaces). A checker that accepted
  anything would pass the layouts too, so it is also run on wrong paths and on layouts
  with a misspelled field, and must reject them;
- both layouts plot the same series and the same XY pairs;
- in a 2 s bag recorded by the launcher: each layout topic is in the bag with the graph's
  type, each path decodes (rosbags, with the bag's own schemas) to a finite number in the
  first message of its topic, and the two topics of each XY plot hold one message per
  step with equal log times and header stamps. Both tools pair x with y from two topics:
  Foxglove by index, PlotJuggler by time stamp (it refuses an XY curve whose series do not
  share one time axis).
"""

from __future__ import annotations

import copy
import json
import math
import numbers
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import pytest

from helpers.bags import MSG_DIR, read_with_rosbags
from helpers.params import value
from helpers.procs import ROOT

LAYOUT_DIR = ROOT / "layouts"
FOXGLOVE = LAYOUT_DIR / "foxglove-suspension.json"
PLOTJUGGLER = LAYOUT_DIR / "plotjuggler-suspension.xml"
TOPICS_RS = ROOT / "crates" / "dbw-msgs" / "src" / "topics.rs"
PACKAGE_XML = ROOT / "msgs" / "package.xml"

TIME = "builtin_interfaces/Time"
NUMERIC = {"bool", "byte", "char", "int8", "uint8", "int16", "uint16", "int32", "uint32",
           "int64", "uint64", "float32", "float64"}
PRIMITIVES = NUMERIC | {"string", "wstring"}


# ---------------------------------------------------------------------------------------
# The graph's topics and the message definitions.
# ---------------------------------------------------------------------------------------


def _fn_body(text: str, fn: str) -> str:
    """The brace-delimited body of `fn NAME(` in Rust source `text`."""
    m = re.search(rf"\bfn {fn}\s*\(", text)
    assert m, f"no fn {fn} in {TOPICS_RS}"
    start = text.index("{", m.end())
    depth = 0
    for i in range(start, len(text)):
        depth += {"{": 1, "}": -1}.get(text[i], 0)
        if depth == 0:
            return text[start:i + 1]
    raise AssertionError(f"unbalanced braces in fn {fn} of {TOPICS_RS}")


def project_package() -> str:
    """The interface package of msgs/ (its package.xml <name>)."""
    name = ET.parse(PACKAGE_XML).getroot().findtext("name")
    assert name, f"no <name> in {PACKAGE_XML}"
    return name.strip()


def _ament_prefixes() -> list[Path]:
    """Where installed ROS packages keep share/<pkg>/msg: AMENT_PREFIX_PATH (set by
    scripts/ros-env.sh), then the project's venv in case the variable is not set."""
    out = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(":") if p]
    return out + [ROOT / ".venv"]


def _installed_type(name: str) -> str | None:
    """`pkg/Name` of the one installed package defining msg/Name.msg, None unless exactly one."""
    found = {p.parent.parent.name for prefix in _ament_prefixes()
             for p in (prefix / "share").glob(f"*/msg/{name}.msg")}
    return f"{found.pop()}/{name}" if len(found) == 1 else None


def graph_topics() -> dict[str, str | None]:
    """{topic in the root namespace: `pkg/Type`} from GraphTopic::name() and ::type_name()
    in topics.rs (relative names resolve to /name in the root namespace)."""
    text = TOPICS_RS.read_text()
    names = dict(re.findall(r'GraphTopic::(\w+)\s*=>\s*"([^"]+)"', _fn_body(text, "name")))
    types = dict(re.findall(r"GraphTopic::(\w+)\s*=>\s*msg::(\w+)::type_name\(\)",
                            _fn_body(text, "type_name")))
    # An empty parse would make every topic check fail for the wrong reason, or a later
    # rewrite of topics.rs pass nothing through: demand both tables, over the same variants.
    assert names and set(names) == set(types), f"topics.rs: names {names}, types {types}"
    package = project_package()
    out = {}
    for variant, name in names.items():
        struct = types[variant]
        topic = name if name.startswith("/") else "/" + name
        own = MSG_DIR / f"{struct}.msg"
        out[topic] = f"{package}/{struct}" if own.exists() else _installed_type(struct)
    return out


@dataclass(frozen=True)
class Field:
    name: str
    type: str  # a primitive or `pkg/Name`
    array: bool


def parse_msg(text: str, package: str) -> dict[str, Field]:
    """The fields of a .msg definition (`type name [default]` lines; constants, with `=`,
    are not fields), with nested types as `pkg/Name`."""
    fields: dict[str, Field] = {}
    for raw in text.splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line or "=" in line:
            continue
        parts = line.split()
        assert len(parts) >= 2, f"not a field line: {raw!r}"
        ty, name = parts[0], parts[1]
        base = ty.split("[", 1)[0].split("<=", 1)[0]
        if base not in PRIMITIVES:
            if base == "Header":  # the one unqualified type ROS resolves outside the package
                base = "std_msgs/Header"
            elif "/" not in base:
                base = f"{package}/{base}"
            base = base.replace("/msg/", "/")
        fields[name] = Field(name, base, "[" in ty)
    return fields


class Definitions:
    """Message definitions by `pkg/Name`: the project's from msgs/msg (the source the
    nodes and the bag schemas are generated from), the others from the installed ROS
    packages."""

    def __init__(self) -> None:
        self.package = project_package()
        self._cache: dict[str, dict[str, Field]] = {}

    def fields(self, type_name: str) -> dict[str, Field]:
        if type_name not in self._cache:
            package, name = type_name.split("/")
            if package == self.package:
                candidates = [MSG_DIR / f"{name}.msg"]
            else:
                candidates = [p / "share" / package / "msg" / f"{name}.msg"
                              for p in _ament_prefixes()]
            path = next((c for c in candidates if c.exists()), None)
            if path is None:
                raise PathError(f"no definition of {type_name} (looked in {candidates})")
            self._cache[type_name] = parse_msg(path.read_text(), package)
        return self._cache[type_name]


# ---------------------------------------------------------------------------------------
# Path checkers, one per tool's syntax.
# ---------------------------------------------------------------------------------------


class PathError(ValueError):
    pass


def _leaf_type(defs: Definitions, msg_type: str, fields: list[str], time_is_leaf: bool) -> str:
    """The type the field chain ends on; PathError at the first part that is not a field."""
    ty = msg_type
    for i, part in enumerate(fields):
        if ty in PRIMITIVES or (time_is_leaf and ty == TIME):
            raise PathError(f"{'.'.join(fields[:i]) or 'the message'} is a {ty}: "
                            f"it has no field {part!r}")
        known = defs.fields(ty)
        if part not in known:
            raise PathError(f"{ty} has no field {part!r} (it has {sorted(known)})")
        if known[part].array:
            raise PathError(f"{ty}.{part} is an array: these layouts index no arrays")
        ty = known[part].type
    return ty


def _check_fields(topics, defs, path, topic, fields, numeric, time_is_leaf) -> None:
    if topic not in topics:
        raise PathError(f"{path!r}: no topic {topic} in the graph ({sorted(topics)})")
    if topics[topic] is None:
        raise PathError(f"{path!r}: the type of {topic} has no definition here")
    if not numeric:
        return
    if not fields:
        raise PathError(f"{path!r} names a whole message, not a number")
    try:
        leaf = _leaf_type(defs, topics[topic], fields, time_is_leaf)
    except PathError as e:
        raise PathError(f"{path!r}: {e}") from None
    # PlotJuggler turns a builtin_interfaces/Time into one number (seconds); Foxglove
    # plots its sec and nanosec fields.
    if leaf not in NUMERIC and not (time_is_leaf and leaf == TIME):
        raise PathError(f"{path!r} ends on a {leaf}, not a number")


# Foxglove message path, the plain form: /topic.field.field (no filters, slices, modifiers
# or quoted topic names: none of the graph's topic names needs them).
_FOXGLOVE_PATH = re.compile(r"(/[A-Za-z0-9_/]*[A-Za-z0-9_])((?:\.[A-Za-z_][A-Za-z0-9_]*)*)")


def check_foxglove_path(path, topics, defs, numeric=True) -> tuple[str, tuple[str, ...]]:
    """(topic, fields) of a Foxglove message path, or PathError."""
    m = _FOXGLOVE_PATH.fullmatch(path)
    if not m:
        raise PathError(f"{path!r} is not a plain /topic.field.field path")
    topic, fields = m.group(1), [p for p in m.group(2).split(".") if p]
    _check_fields(topics, defs, path, topic, fields, numeric, time_is_leaf=False)
    return topic, tuple(fields)


def check_plotjuggler_series(name, topics, defs) -> tuple[str, tuple[str, ...]]:
    """(topic, fields) of a PlotJuggler ROS 2 series name /topic/field/field, or PathError.
    The topic is the longest graph topic the name starts with (topic names hold '/'
    too)."""
    owners = [t for t in topics if name.startswith(t + "/")]
    if not owners:
        raise PathError(f"{name!r}: starts with no graph topic ({sorted(topics)})")
    topic = max(owners, key=len)
    fields = name[len(topic) + 1:].split("/")
    if not all(re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", f) for f in fields):
        raise PathError(f"{name!r}: {fields} are not field names")
    _check_fields(topics, defs, name, topic, fields, numeric=True, time_is_leaf=True)
    return topic, tuple(fields)


# ---------------------------------------------------------------------------------------
# The layouts: what they reference, and their structure.
# ---------------------------------------------------------------------------------------


def load_foxglove(text: str | None = None) -> dict:
    return json.loads(FOXGLOVE.read_text() if text is None else text)


def load_plotjuggler(text: str | None = None) -> ET.Element:
    return ET.fromstring(PLOTJUGGLER.read_text() if text is None else text)


def panel_type(panel_id: str) -> str:
    """Foxglove panel ids are `Type!unique`."""
    return panel_id.split("!", 1)[0]


def foxglove_refs(doc: dict) -> list[tuple[str, str, str, bool]]:
    """(panel id, role, path, numeric) for every message path of the layout: Plot series
    ("y") and custom x-axis ("x"), Raw Messages topic ("raw", any message)."""
    refs = []
    for pid, cfg in doc["configById"].items():
        kind = panel_type(pid)
        if kind == "Plot":
            for p in cfg.get("paths", []):
                refs.append((pid, "y", p.get("value"), True))
            if cfg.get("xAxisVal") in ("custom", "currentCustom"):
                refs.append((pid, "x", (cfg.get("xAxisPath") or {}).get("value"), True))
        elif kind == "RawMessages":
            refs.append((pid, "raw", cfg.get("topicPath"), False))
        else:
            # A panel type whose paths are not read here would go unchecked.
            refs.append((pid, "unknown", f"<panel type {kind} not checked>", False))
    return refs


def plotjuggler_plots(root: ET.Element) -> list[ET.Element]:
    return root.findall(".//DockArea/plot")


def plotjuggler_refs(root: ET.Element) -> list[tuple[str, str, str]]:
    """(plot mode, role, series name) for every curve: time series by name, XY curves by
    curve_x/curve_y (an XY curve's name is only its label)."""
    refs = []
    for plot in plotjuggler_plots(root):
        mode = plot.get("mode")
        for c in plot.findall("curve"):
            if c.get("curve_x") is not None or c.get("curve_y") is not None:
                refs += [(mode, "x", c.get("curve_x")), (mode, "y", c.get("curve_y"))]
            else:
                refs.append((mode, "y", c.get("name")))
    return refs


def foxglove_problems(doc: dict, topics, defs) -> list[str]:
    """Every layout path that does not resolve (empty when all do)."""
    problems = []
    for pid, role, path, numeric in foxglove_refs(doc):
        if role == "unknown" or not isinstance(path, str):
            problems.append(f"{pid} ({role}): {path!r}")
            continue
        try:
            check_foxglove_path(path, topics, defs, numeric=numeric)
        except PathError as e:
            problems.append(f"{pid} ({role}): {e}")
    return problems


def plotjuggler_problems(root: ET.Element, topics, defs) -> list[str]:
    problems = []
    for mode, role, name in plotjuggler_refs(root):
        if not isinstance(name, str):
            problems.append(f"{mode} curve ({role}): no series name")
            continue
        try:
            check_plotjuggler_series(name, topics, defs)
        except PathError as e:
            problems.append(f"{mode} curve ({role}): {e}")
    return problems


def _mosaic_leaves(node, where: str, problems: list[str]) -> list[str]:
    """The panel ids of a react-mosaic tree (a leaf is an id; a split has direction,
    first, second and optionally splitPercentage, in percent)."""
    if isinstance(node, str):
        return [node]
    if not isinstance(node, dict):
        problems.append(f"layout{where}: {node!r} is neither a panel id nor a split")
        return []
    if node.get("direction") not in ("row", "column"):
        problems.append(f"layout{where}: direction {node.get('direction')!r}")
    pct = node.get("splitPercentage", 50)
    if not isinstance(pct, (int, float)) or not 0 < pct < 100:
        problems.append(f"layout{where}: splitPercentage {pct!r}")
    leaves = []
    for side in ("first", "second"):
        if side not in node:
            problems.append(f"layout{where}: no {side}")
        else:
            leaves += _mosaic_leaves(node[side], f"{where}.{side}", problems)
    return leaves


def foxglove_structure_problems(doc: dict) -> list[str]:
    problems = []
    expected = {"configById": dict, "layout": (dict, str), "globalVariables": dict,
                "userNodes": dict, "playbackConfig": dict}
    for key, ty in expected.items():
        if not isinstance(doc.get(key), ty):
            problems.append(f"top-level {key}: {type(doc.get(key)).__name__}")
    if problems:
        return problems
    leaves = _mosaic_leaves(doc["layout"], "", problems)
    if len(leaves) != len(set(leaves)):
        problems.append(f"a panel is twice in the layout: {leaves}")
    configured = set(doc["configById"])
    for pid in sorted(configured - set(leaves)):
        problems.append(f"{pid} is configured but not in the layout (it would not show)")
    for pid in sorted(set(leaves) - configured):
        problems.append(f"{pid} is in the layout but has no config")
    for pid, cfg in doc["configById"].items():
        if "!" not in pid:
            problems.append(f"{pid}: a panel id is Type!unique")
        kind = panel_type(pid)
        if kind == "Plot":
            paths = cfg.get("paths")
            if not isinstance(paths, list) or not paths:
                problems.append(f"{pid}: no series in paths")
                paths = []
            for p in paths:
                if not (isinstance(p, dict) and isinstance(p.get("value"), str)
                        and isinstance(p.get("enabled"), bool)
                        and p.get("timestampMethod") in ("receiveTime", "headerStamp")):
                    problems.append(f"{pid}: series {p!r} lacks value/enabled/timestampMethod")
            if cfg.get("xAxisVal") not in ("timestamp", "index", "custom", "currentCustom"):
                problems.append(f"{pid}: xAxisVal {cfg.get('xAxisVal')!r}")
            if cfg.get("xAxisVal") in ("custom", "currentCustom") and not (
                    isinstance(cfg.get("xAxisPath"), dict)
                    and isinstance(cfg["xAxisPath"].get("value"), str)):
                problems.append(f"{pid}: xAxisVal {cfg['xAxisVal']} without an xAxisPath")
            if cfg.get("legendDisplay", "floating") not in ("floating", "top", "left", "none"):
                problems.append(f"{pid}: legendDisplay {cfg.get('legendDisplay')!r}")
        elif kind == "RawMessages":
            if not isinstance(cfg.get("topicPath"), str):
                problems.append(f"{pid}: no topicPath")
            if cfg.get("diffMethod", "custom") not in ("custom", "previous message"):
                problems.append(f"{pid}: diffMethod {cfg.get('diffMethod')!r}")
        else:
            problems.append(f"{pid}: panel type {kind} is not checked here")
    return problems


def _splitter_problems(el: ET.Element, where: str, problems: list[str]) -> None:
    children = list(el)
    if el.get("orientation") not in ("|", "-"):
        problems.append(f"{where}: orientation {el.get('orientation')!r}")
    if el.get("count") != str(len(children)):
        problems.append(f"{where}: count {el.get('count')!r} but {len(children)} children")
    try:
        sizes = [float(s) for s in (el.get("sizes") or "").split(";") if s]
    except ValueError:
        sizes = []
    if len(sizes) != len(children) or any(s <= 0 for s in sizes) or abs(sum(sizes) - 1) > 0.01:
        problems.append(f"{where}: sizes {el.get('sizes')!r} for {len(children)} children")
    for i, child in enumerate(children):
        here = f"{where}/{child.tag}[{i}]"
        if child.tag == "DockSplitter":
            _splitter_problems(child, here, problems)
        elif child.tag == "DockArea":
            plots = child.findall("plot")
            if len(plots) != 1 or len(child) != 1:
                problems.append(f"{here}: {len(plots)} plots, {len(child)} children (1 plot)")
                continue
            _plot_problems(plots[0], f"{here} {child.get('name')!r}", problems)
        else:
            problems.append(f"{here}: neither DockSplitter nor DockArea")


def _plot_problems(plot: ET.Element, where: str, problems: list[str]) -> None:
    mode = plot.get("mode")
    if mode not in ("TimeSeries", "XYPlot"):
        problems.append(f"{where}: mode {mode!r}")
    if plot.get("style", "Lines") not in ("Lines", "LinesAndDots", "Dots", "Sticks", "Steps",
                                          "StepsInv"):
        problems.append(f"{where}: style {plot.get('style')!r}")
    curves = plot.findall("curve")
    if not curves:
        problems.append(f"{where}: no curves")
    for c in curves:
        if not c.get("name"):
            # An XY curve without a name makes PlotJuggler ask for one on load.
            problems.append(f"{where}: a curve without a name")
        if not re.fullmatch(r"#[0-9a-fA-F]{6}", c.get("color") or ""):
            problems.append(f"{where}: curve {c.get('name')!r} color {c.get('color')!r}")
        xy = c.get("curve_x") is not None and c.get("curve_y") is not None
        if (mode == "XYPlot") != xy:
            problems.append(f"{where}: curve {c.get('name')!r} in mode {mode} "
                            f"{'has' if xy else 'lacks'} curve_x/curve_y")


def plotjuggler_structure_problems(root: ET.Element) -> list[str]:
    problems = []
    if root.tag != "root":
        return [f"root element {root.tag!r}"]
    main = [t for t in root.findall("tabbed_widget") if t.get("name") == "Main Window"]
    if len(main) != 1:
        return [f"{len(main)} tabbed_widget named 'Main Window' (1)"]
    tabs = main[0].findall("Tab")
    if not tabs:
        problems.append("no Tab")
    for t, tab in enumerate(tabs):
        containers = tab.findall("Container")
        if not tab.get("tab_name") or tab.get("containers") != str(len(containers)) \
                or not containers:
            problems.append(f"Tab[{t}]: tab_name {tab.get('tab_name')!r}, containers "
                            f"{tab.get('containers')!r} for {len(containers)}")
        for c, container in enumerate(containers):
            splitters = container.findall("DockSplitter")
            if len(splitters) != 1 or len(container) != 1:
                problems.append(f"Tab[{t}]/Container[{c}]: one DockSplitter expected")
                continue
            _splitter_problems(splitters[0], f"Tab[{t}]/Container[{c}]/DockSplitter",
                               problems)
    return problems


def foxglove_series(doc, topics, defs):
    """({(topic, fields)} of the plotted series, {(x, y)} of the XY plots)."""
    series, pairs = set(), set()
    for pid, cfg in doc["configById"].items():
        if panel_type(pid) != "Plot":
            continue
        ys = [check_foxglove_path(p["value"], topics, defs) for p in cfg["paths"]]
        series.update(ys)
        if cfg["xAxisVal"] in ("custom", "currentCustom"):
            x = check_foxglove_path(cfg["xAxisPath"]["value"], topics, defs)
            series.add(x)
            pairs.update((x, y) for y in ys)
    return series, pairs


def plotjuggler_series(root, topics, defs):
    series, pairs = set(), set()
    for plot in plotjuggler_plots(root):
        for c in plot.findall("curve"):
            if plot.get("mode") == "XYPlot":
                x = check_plotjuggler_series(c.get("curve_x"), topics, defs)
                y = check_plotjuggler_series(c.get("curve_y"), topics, defs)
                series.update((x, y))
                pairs.add((x, y))
            else:
                series.add(check_plotjuggler_series(c.get("name"), topics, defs))
    return series, pairs


@pytest.fixture(scope="module")
def topics():
    return graph_topics()


@pytest.fixture(scope="module")
def defs():
    return Definitions()


# ---------------------------------------------------------------------------------------
# 1. The files parse and have their tool's structure.
# ---------------------------------------------------------------------------------------


def test_foxglove_layout_parses_and_has_the_layout_structure():
    doc = load_foxglove()
    problems = foxglove_structure_problems(doc)
    assert problems == [], "\n".join(problems)
    kinds = sorted(panel_type(p) for p in doc["configById"])
    print("Foxglove panels:", kinds)
    assert "Plot" in kinds


def test_plotjuggler_layout_parses_and_has_the_layout_structure():
    root = load_plotjuggler()
    problems = plotjuggler_structure_problems(root)
    assert problems == [], "\n".join(problems)
    modes = sorted(p.get("mode") for p in plotjuggler_plots(root))
    print("PlotJuggler plots:", modes)
    assert "XYPlot" in modes and "TimeSeries" in modes


def test_structure_checkers_reject_broken_trees():
    # A panel configured but left out of the mosaic tree would not show in Foxglove.
    doc = load_foxglove()
    some_plot = next(p for p in doc["configById"] if panel_type(p) == "Plot")
    doc["configById"]["Plot!orphan"] = copy.deepcopy(doc["configById"][some_plot])
    assert foxglove_structure_problems(doc) == [
        "Plot!orphan is configured but not in the layout (it would not show)"]

    # A splitter whose count disagrees with its children: PlotJuggler would split the wrong
    # number of times and read past the end of `sizes`.
    root = load_plotjuggler()
    splitter = next(s for s in root.iter("DockSplitter") if s.get("count") == "2")
    splitter.set("count", "3")
    problems = plotjuggler_structure_problems(root)
    assert len(problems) == 1 and "count '3' but 2 children" in problems[0], problems


# ---------------------------------------------------------------------------------------
# 2. Every topic and field path exists.
# ---------------------------------------------------------------------------------------


def test_graph_topics_come_from_topics_rs(topics):
    print("graph topics:", topics)
    # Each data topic's type is one of the project's messages with its .msg file.
    package = project_package()
    own = {t: ty for t, ty in topics.items() if ty and ty.startswith(package + "/")}
    assert own, f"no topic of {package} found in {TOPICS_RS}: {topics}"
    for ty in own.values():
        assert (MSG_DIR / f"{ty.split('/')[1]}.msg").exists(), ty


def test_every_foxglove_path_resolves(topics, defs):
    doc = load_foxglove()
    refs = foxglove_refs(doc)
    print("\n".join(f"{pid} {role}: {path}" for pid, role, path, _ in refs))
    assert refs
    problems = foxglove_problems(doc, topics, defs)
    assert problems == [], "\n".join(problems)


def test_every_plotjuggler_series_resolves(topics, defs):
    root = load_plotjuggler()
    refs = plotjuggler_refs(root)
    print("\n".join(f"{mode} {role}: {name}" for mode, role, name in refs))
    assert refs
    problems = plotjuggler_problems(root, topics, defs)
    assert problems == [], "\n".join(problems)


def test_both_layouts_plot_the_same_series(topics, defs):
    fox, fox_xy = foxglove_series(load_foxglove(), topics, defs)
    pj, pj_xy = plotjuggler_series(load_plotjuggler(), topics, defs)
    assert fox == pj, f"only in Foxglove: {sorted(fox - pj)}; only in PlotJuggler: {sorted(pj - fox)}"
    assert fox_xy and fox_xy == pj_xy, f"XY pairs: Foxglove {fox_xy}, PlotJuggler {pj_xy}"


# Valid paths the layouts do not use, so that the checker is seen to accept the syntax
# rules it claims (header fields, integer fields), not only the layouts' own paths.
@pytest.mark.parametrize("syntax, path", [
    ("foxglove", "/car_state.header.stamp.sec"),
    ("foxglove", "/car_state.step"),
    ("foxglove", "/damper_command.kind"),
    ("plotjuggler", "/car_state/header/stamp"),
    ("plotjuggler", "/damper_state/kind"),
])
def test_checker_accepts_valid_paths(topics, defs, syntax, path):
    check = check_foxglove_path if syntax == "foxglove" else check_plotjuggler_series
    topic, fields = check(path, topics, defs)
    assert topic in topics and fields


@pytest.mark.parametrize("syntax, path, why", [
    ("foxglove", "/car_state.sprung_acceleration_m_s", "has no field 'sprung_acceleration_m_s'"),
    ("foxglove", "/car_states.sprung_acceleration_m_s2", "no topic /car_states"),
    ("foxglove", "/car_state.header.stamp.secs", "has no field 'secs'"),
    ("foxglove", "/car_state.step.value", "is a uint64: it has no field 'value'"),
    ("foxglove", "/car_state.header.frame_id", "ends on a string"),
    ("foxglove", "/car_state.header.stamp", "ends on a builtin_interfaces/Time"),
    ("foxglove", "/car_state", "names a whole message"),
    ("foxglove", "/damper_command.KIND_CURRENT", "has no field 'KIND_CURRENT'"),
    ("foxglove", "/damper_state.force_n.@abs", "not a plain"),
    ("plotjuggler", "/car_state/sprung_acceleration_m_s", "has no field 'sprung_acceleration_m_s'"),
    ("plotjuggler", "/car_state.sprung_acceleration_m_s2", "starts with no graph topic"),
    ("plotjuggler", "/car_state/header/stamp/sec", "is a builtin_interfaces/Time"),
    ("plotjuggler", "/car_state/header/frame_id", "ends on a string"),
    ("plotjuggler", "/damper_state/", "not field names"),
])
def test_checker_rejects_wrong_paths(topics, defs, syntax, path, why):
    check = check_foxglove_path if syntax == "foxglove" else check_plotjuggler_series
    with pytest.raises(PathError) as e:
        check(path, topics, defs)
    assert why in str(e.value), str(e.value)


# A misspelled field in the layout file itself must fail the layout's check: the real file
# with one name changed (a y series, an x axis, an XY curve's x).
@pytest.mark.parametrize("layout, original, misspelled", [
    ("foxglove", '"/car_state.sprung_acceleration_m_s2"', '"/car_state.sprung_acceleration_m_s"'),
    ("foxglove", '"/damper_stroke.suspension_velocity_m_s"', '"/damper_stroke.suspension_velocity"'),
    ("plotjuggler", '"/car_state/tyre_deflection_m"', '"/car_state/tire_deflection_m"'),
    ("plotjuggler", 'curve_x="/damper_stroke/suspension_velocity_m_s"',
     'curve_x="/damper_stroke/suspension_speed_m_s"'),
])
def test_a_misspelled_field_fails_the_layout_check(topics, defs, layout, original, misspelled):
    path = FOXGLOVE if layout == "foxglove" else PLOTJUGGLER
    text = path.read_text()
    assert text.count(original) == 1, f"{original} is not once in {path.name}: fix this test"
    broken = text.replace(original, misspelled)
    if layout == "foxglove":
        problems = foxglove_problems(load_foxglove(broken), topics, defs)
    else:
        problems = plotjuggler_problems(load_plotjuggler(broken), topics, defs)
    bad = misspelled.split('"')[1]
    assert len(problems) == 1 and repr(bad) in problems[0], problems


# ---------------------------------------------------------------------------------------
# 3. A recorded bag: the topics are there and every path decodes to a number.
# ---------------------------------------------------------------------------------------


def _decode(msg, fields):
    """The value at `fields` of a rosbags message; a builtin_interfaces/Time as seconds
    (the number PlotJuggler plots for it)."""
    v = msg
    for f in fields:
        v = getattr(v, f)
    if hasattr(v, "sec") and hasattr(v, "nanosec"):
        v = v.sec + v.nanosec * 1e-9
    return v


def test_layout_paths_decode_to_numbers_in_a_recorded_bag(launch, tmp_path, topics, defs):
    duration_s = 2
    h = value("simulation.yaml", "/**", "control_period_s")
    n = round(duration_s / h)
    bag = tmp_path / "bag"
    run = launch(["--duration-s", str(duration_s), "--record", str(bag)])
    rc = run.wait()
    assert rc is not None, "the launcher did not end:\n" + run.diagnostics()
    # What this test needs is the bag, so it asks the recorder, not the launcher's exit
    # status: that also covers the indices report written after the run (damp-by-wire
    # graph-report, tested in test_lockstep_run.py and test_bags.py), which says nothing
    # about the bag and fails whenever damp-by-wire and the nodes are built from different
    # sources.
    log_path = run.run_dir / "recorder.log"
    recorder_log = log_path.read_text(errors="replace") if log_path.exists() else ""
    assert re.search(r"bag \S+ finished: \d+ messages .*; 0 missing", recorder_log), (
        f"the recorder did not finish its bag (launcher exit {rc}):\n{recorder_log}\n"
        + run.diagnostics())
    if rc != 0:
        print(f"launcher exit {rc} after the recorder finished its bag:\n{run.stderr()[-800:]}")
    view = read_with_rosbags(bag)
    assert not view.errors, view.errors[:5]

    fox_doc, pj_root = load_foxglove(), load_plotjuggler()
    refs = [("foxglove", pid, check_foxglove_path(p, topics, defs, numeric=num), num)
            for pid, _role, p, num in foxglove_refs(fox_doc)]
    refs += [("plotjuggler", f"{mode} {role}", check_plotjuggler_series(name, topics, defs), True)
             for mode, role, name in plotjuggler_refs(pj_root)]
    assert refs
    for tool, where, (topic, fields), numeric in refs:
        assert topic in view.connections, f"{tool} {where}: {topic} not in the bag " \
                                          f"({sorted(view.connections)})"
        got = view.connections[topic]["msgtype"].replace("/msg/", "/")
        assert got == topics[topic], f"{topic}: type {got} in the bag, {topics[topic]} in topics.rs"
        msgs = view.messages[topic]
        assert len(msgs) == n, f"{topic}: {len(msgs)} messages, expected {n}"
        if numeric:
            v = _decode(msgs[0].msg, fields)
            print(f"{tool:11} {topic}/{'/'.join(fields)} = {v!r}")
            assert isinstance(v, numbers.Real) and math.isfinite(v), \
                f"{tool} {where}: {topic} {'.'.join(fields)} decodes to {v!r}"

    # The XY plots pair two topics: one message per step on each, the k-th of both with
    # the same log time (what both tools take as the message time by default) and the
    # same header stamp (PlotJuggler's "use header stamp" option).
    _, fox_xy = foxglove_series(fox_doc, topics, defs)
    _, pj_xy = plotjuggler_series(pj_root, topics, defs)
    for (xt, _), (yt, _) in fox_xy | pj_xy:
        xs, ys = view.messages[xt], view.messages[yt]
        assert len(xs) == len(ys) == n, f"{xt}: {len(xs)}, {yt}: {len(ys)} messages"
        assert [m.log_time_ns for m in xs] == [m.log_time_ns for m in ys], \
            f"{xt} and {yt} differ in log times: an XY plot would pair different steps"
        assert [(m.msg.header.stamp.sec, m.msg.header.stamp.nanosec) for m in xs] == \
            [(m.msg.header.stamp.sec, m.msg.header.stamp.nanosec) for m in ys], \
            f"{xt} and {yt} differ in header stamps"
        assert [m.msg.step for m in xs] == [m.msg.step for m in ys] == list(range(n))
