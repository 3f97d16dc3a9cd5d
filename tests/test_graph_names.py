"""The ROS 2 graph as rclpy sees it: node names, topic names and types, and who publishes
them, in the root namespace and under --namespace."""

from __future__ import annotations

import time

from helpers.procs import wait_until

TYPES = {
    "road_profile": "suspension_msgs/msg/RoadProfile",
    "car_state": "suspension_msgs/msg/CarState",
    "damper_command": "suspension_msgs/msg/DamperCommand",
    "damper_state": "suspension_msgs/msg/DamperState",
}
PUBLISHER = {
    "road_profile": "road_generator",
    "car_state": "quarter_car",
    "damper_command": "controller",
    "damper_state": "damper",
}
NODES = ("road_generator", "quarter_car", "controller", "damper")


def expected_topics(ns: str) -> dict[str, str]:
    prefix = "" if ns == "/" else ns
    out = {f"{prefix}/{name}": t for name, t in TYPES.items()}
    out["/clock"] = "rosgraph_msgs/msg/Clock"
    out["/rosout"] = "rcl_interfaces/msg/Log"
    return out


def discover(probe, ns: str, timeout_s: float = 10.0):
    """Polls the graph until every node and topic is there (or timeout); returns what was
    last seen."""
    want_nodes = {(n, ns) for n in NODES}
    want_topics = expected_topics(ns)
    seen = {}

    def complete():
        seen["nodes"] = set(probe.get_node_names_and_namespaces())
        seen["topics"] = {name: list(types) for name, types in probe.get_topic_names_and_types()}
        return want_nodes <= seen["nodes"] and all(t in seen["topics"] for t in want_topics)

    wait_until(complete, timeout_s, 0.2)
    return seen["nodes"], seen["topics"]


def check_graph(ros, run, ns: str):
    probe = ros.node("graph_probe")
    ros.start_spinning()
    t0 = time.monotonic()
    nodes, topics = discover(probe, ns)
    took = time.monotonic() - t0
    print(f"discovery took {took:.1f} s; nodes {sorted(nodes)}; topics {sorted(topics)}")
    assert run.popen.poll() is None, "the launcher ended early:\n" + run.diagnostics()

    for n in NODES:
        assert (n, ns) in nodes, f"node {n} not in namespace {ns}: {sorted(nodes)}\n{run.diagnostics()}"
    for name, t in expected_topics(ns).items():
        assert name in topics, f"topic {name} missing: {sorted(topics)}"
        if name == "/clock":
            # The single-type check of /clock is test_clock_has_one_type's.
            assert t in topics[name], f"{name}: types {topics[name]}, expected {t} among them"
        else:
            assert topics[name] == [t], f"{name}: types {topics[name]}, expected [{t}]"

    # Who publishes what: the node of the README's table, in the namespace.
    prefix = "" if ns == "/" else ns
    for topic, node in PUBLISHER.items():
        pubs = {(i.node_name, i.node_namespace) for i in probe.get_publishers_info_by_topic(f"{prefix}/{topic}")}
        assert pubs == {(node, ns)}, f"publishers of {prefix}/{topic}: {pubs}"
    clock_pubs = {(i.node_name, i.node_namespace, i.topic_type) for i in probe.get_publishers_info_by_topic("/clock")}
    assert clock_pubs == {("quarter_car", ns, "rosgraph_msgs/msg/Clock")}, f"publishers of /clock: {clock_pubs}"
    # The probe itself has no rosout publisher: every /rosout writer is a project node.
    rosout_pubs = {(i.node_name, i.node_namespace) for i in probe.get_publishers_info_by_topic("/rosout")}
    assert {(n, ns) for n in NODES} <= rosout_pubs, f"publishers of /rosout: {rosout_pubs}"
    return nodes, topics


def test_graph_names(ros, launch):
    run = launch(["--duration-s", "40"])
    check_graph(ros, run, "/")


def test_graph_names_in_namespace(ros, launch):
    run = launch(["--duration-s", "40", "--namespace", "/car1"])
    nodes, topics = check_graph(ros, run, "/car1")
    # Nothing of the graph is left in the root namespace (but /clock and /rosout).
    for name in TYPES:
        assert f"/{name}" not in topics, f"/{name} exists outside /car1: {sorted(topics)}"
    for n in NODES:
        assert (n, "/") not in nodes, f"node /{n} exists outside /car1"


def test_clock_has_one_type(ros, launch):
    """/clock is rosgraph_msgs/msg/Clock and nothing else: a topic with two types is what
    `ros2 topic` and rosbag2 refuse, and a reader of the wrong type never matches the
    plant's writer under Fast DDS."""
    run = launch(["--duration-s", "40"])
    probe = ros.node("clock_probe")
    ros.start_spinning()
    discover(probe, "/")
    assert run.popen.poll() is None, "the launcher ended early:\n" + run.diagnostics()
    types = dict(probe.get_topic_names_and_types()).get("/clock")
    readers = sorted(
        (i.node_name, i.topic_type) for i in probe.get_subscriptions_info_by_topic("/clock")
    )
    assert types == ["rosgraph_msgs/msg/Clock"], (
        f"/clock has the types {types}; its readers (node, type): {readers}"
    )
