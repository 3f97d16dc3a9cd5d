"""The ROS 2 graph as rclpy sees it: node names, topic names and types, and who publishes
them, in the root namespace and under --namespace."""

from __future__ import annotations

import time


TYPES = {
    "road_profile": "suspension_msgs/msg/RoadProfile",
    "car_state": "suspension_msgs/msg/CarState",
    "damper_stroke": "suspension_msgs/msg/DamperStroke",
    "damper_command": "suspension_msgs/msg/DamperCommand",
    "damper_state": "suspension_msgs/msg/DamperState",
}
PUBLISHER = {
    "road_profile": "road_generator",
    "car_state": "quarter_car",
    "damper_stroke": "quarter_car",
    "damper_command": "controller",
    "damper_state": "damper",
}
NODES = ("road_generator", "quarter_car", "controller", "damper")


def expected_topics(ns: str) -> dict[str, str]:
    prefix = "" if ns == "/" else ns
    out = {f"{prefix}/{name}": t for name, t in TYPES.items()}
    # A namespaced graph has its own clock (sim.sh remaps /clock to NS/clock).
    out[f"{prefix}/clock"] = "rosgraph_msgs/msg/Clock"
    out["/rosout"] = "rcl_interfaces/msg/Log"
    return out


def discover(probe, ns: str, run):
    """Polls the graph until every node and topic is there, or the launcher exited (the
    real-time runs probed here last 40 s of wall time on any machine); returns what was
    last seen. RustDDS announces its participants (SPDP) every 10 s; when the first
    announcement is lost on a busy machine, discovery takes until the next one."""
    want_nodes = {(n, ns) for n in NODES}
    want_topics = expected_topics(ns)
    seen = {}

    def complete():
        seen["nodes"] = set(probe.get_node_names_and_namespaces())
        seen["topics"] = {name: list(types) for name, types in probe.get_topic_names_and_types()}
        return want_nodes <= seen["nodes"] and all(t in seen["topics"] for t in want_topics)

    run.wait_for(complete, interval_s=0.2)
    return seen["nodes"], seen["topics"]


def endpoint_owners(probe, ns: str) -> dict[str, list]:
    """Who rclpy says publishes each data topic ('_CREATED_BY_BARE_DDS_APP_' when the
    endpoint is known but its participant's ROS node information never arrived)."""
    prefix = "" if ns == "/" else ns
    return {
        f"{prefix}/{t}": sorted((i.node_name, i.node_namespace)
                                for i in probe.get_publishers_info_by_topic(f"{prefix}/{t}"))
        for t in TYPES
    }


def check_graph(ros, run, ns: str):
    assert run.wait_graph_matched(), "the graph did not come together:\n" + run.diagnostics()
    probe = ros.node("graph_probe")
    ros.start_spinning()
    t0 = time.monotonic()
    nodes, topics = discover(probe, ns, run)
    took = time.monotonic() - t0
    print(f"discovery took {took:.1f} s; nodes {sorted(nodes)}; topics {sorted(topics)}")
    assert run.popen.poll() is None, "the launcher ended early:\n" + run.diagnostics()

    missing = [n for n in NODES if (n, ns) not in nodes]
    assert not missing, (
        f"nodes {missing} not in {ns} after {took:.1f} s: the graph lists {sorted(nodes)}; "
        f"endpoints and the node rclpy attributes them to: {endpoint_owners(probe, ns)}\n"
        + run.diagnostics()
    )
    for name, t in expected_topics(ns).items():
        assert name in topics, f"topic {name} missing: {sorted(topics)}"
        if name.endswith("/clock"):
            # The single-type check of /clock is test_clock_has_one_type's.
            assert t in topics[name], f"{name}: types {topics[name]}, expected {t} among them"
        else:
            assert topics[name] == [t], f"{name}: types {topics[name]}, expected [{t}]"

    # Who publishes what: the node of the README's table, in the namespace.
    prefix = "" if ns == "/" else ns
    for topic, node in PUBLISHER.items():
        pubs = {(i.node_name, i.node_namespace) for i in probe.get_publishers_info_by_topic(f"{prefix}/{topic}")}
        assert pubs == {(node, ns)}, f"publishers of {prefix}/{topic}: {pubs}"
    clock_pubs = {(i.node_name, i.node_namespace, i.topic_type)
                  for i in probe.get_publishers_info_by_topic(f"{prefix}/clock")}
    assert clock_pubs == {("quarter_car", ns, "rosgraph_msgs/msg/Clock")}, f"publishers of {prefix}/clock: {clock_pubs}"
    if ns != "/":
        root_clock = [(i.node_name, i.node_namespace) for i in probe.get_publishers_info_by_topic("/clock")]
        assert not root_clock, f"/clock is published outside {ns} by {root_clock}"
    # The probe itself has no rosout publisher: every /rosout writer is a project node.
    rosout_pubs = {(i.node_name, i.node_namespace) for i in probe.get_publishers_info_by_topic("/rosout")}
    assert {(n, ns) for n in NODES} <= rosout_pubs, f"publishers of /rosout: {rosout_pubs}"
    return nodes, topics


# The graph is probed in real time: a lockstep run keeps both cores busy, and while it
# does, Fast DDS (rclpy) was seen to miss some of RustDDS's endpoint announcements for
# tens of seconds (README, "Known limitations"); real time leaves the CPU to discovery.
def test_graph_names(ros, launch):
    run = launch(["--duration-s", "40", "--mode", "realtime"])
    check_graph(ros, run, "/")


def test_graph_names_in_namespace(ros, launch):
    run = launch(["--duration-s", "40", "--mode", "realtime", "--namespace", "/car1"])
    nodes, topics = check_graph(ros, run, "/car1")
    # Nothing of the graph is left in the root namespace (but /rosout, and the /clock
    # readers ros2-client's spinner makes in every node: nobody publishes /clock).
    for name in TYPES:
        assert f"/{name}" not in topics, f"/{name} exists outside /car1: {sorted(topics)}"

    for n in NODES:
        assert (n, "/") not in nodes, f"node /{n} exists outside /car1"

