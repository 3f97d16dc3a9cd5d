"""The standard parameter services of the Rust nodes, from rclpy: list, get, set (live and
validated), describe."""

from __future__ import annotations

from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from helpers.params import value


def param_value(pv):
    """The Python value of an rcl_interfaces/ParameterValue."""
    return {
        ParameterType.PARAMETER_BOOL: lambda: pv.bool_value,
        ParameterType.PARAMETER_INTEGER: lambda: pv.integer_value,
        ParameterType.PARAMETER_DOUBLE: lambda: pv.double_value,
        ParameterType.PARAMETER_STRING: lambda: pv.string_value,
    }.get(pv.type, lambda: ("<type", pv.type))()


def services_ready(client, run) -> bool:
    """Waits until `client`'s parameter services are there, or the launcher exited (the
    real-time run lasts 120 s of wall time on any machine)."""
    return run.wait_for(lambda: client.wait_for_services(timeout_sec=1.0), interval_s=0.0)


def test_parameters(ros, launch):
    # Real time, for discovery's sake; the probe joins a running graph (see
    # test_graph_names and Launch.wait_graph_matched).
    run = launch(["--duration-s", "120", "--mode", "realtime"])
    assert run.wait_graph_matched(), "the graph did not come together:\n" + run.diagnostics()
    node = ros.node("param_probe")
    ros.start_spinning()
    client = AsyncParameterClient(node, "controller")
    assert services_ready(client, run), (
        f"the /controller parameter services were not ready before the run ended; the graph lists the "
        f"services {sorted(s for s, _ in node.get_service_names_and_types() if 'controller' in s)} "
        f"and the nodes {sorted(node.get_node_names_and_namespaces())}\n" + run.diagnostics()
    )
    # The node is running (its parameters are live only once it is up).
    assert run.wait_for(lambda: "graph matched" in run.log("quarter_car")), run.diagnostics()

    listed = ros.wait_future(client.list_parameters()).result.names
    print(f"/controller lists {len(listed)} parameters: {sorted(listed)}")
    for name in ("vsc.gain_delta", "fuzzy.deflection_scale_m", "law", "control_period_s", "graph.mode"):
        assert name in listed, f"{name} not listed by /controller: {sorted(listed)}"

    def get(name):
        values = ros.wait_future(client.get_parameters([name])).values
        assert len(values) == 1, f"get {name}: {values}"
        return values[0]

    gain = get("vsc.gain_delta")
    assert gain.type == ParameterType.PARAMETER_DOUBLE
    assert gain.double_value == value("controller.yaml", "controller", "vsc.gain_delta")
    assert param_value(get("law")) == value("controller.yaml", "controller", "law")
    assert param_value(get("graph.mode")) == "realtime"

    def set_(name, ptype, v):
        results = ros.wait_future(client.set_parameters([Parameter(name, ptype, v)])).results
        assert len(results) == 1, f"set {name}: {results}"
        return results[0]

    ok = set_("vsc.gain_delta", Parameter.Type.DOUBLE, 2.0)
    print(f"set vsc.gain_delta = 2.0: successful={ok.successful} reason={ok.reason!r}")
    assert ok.successful, ok.reason
    assert get("vsc.gain_delta").double_value == 2.0

    bad = set_("vsc.gain_delta", Parameter.Type.DOUBLE, -1.0)
    print(f"set vsc.gain_delta = -1.0: successful={bad.successful} reason={bad.reason!r}")
    assert not bad.successful
    assert "vsc.gain_delta" in bad.reason, bad.reason
    assert get("vsc.gain_delta").double_value == 2.0, "a refused set changed the value"

    fixed = set_("actuator", Parameter.Type.STRING, "fd")
    print(f"set actuator = 'fd': successful={fixed.successful} reason={fixed.reason!r}")
    assert not fixed.successful
    assert "actuator" in fixed.reason, fixed.reason
    assert param_value(get("actuator")) == value("controller.yaml", "controller", "actuator")

    wrong = set_("vsc.gain_delta", Parameter.Type.STRING, "large")
    print(f"set vsc.gain_delta = 'large': successful={wrong.successful} reason={wrong.reason!r}")
    assert not wrong.successful
    after = get("vsc.gain_delta")
    assert after.type == ParameterType.PARAMETER_DOUBLE and after.double_value == 2.0, after

    described = ros.wait_future(client.describe_parameters(["vsc.gain_delta"])).descriptors
    assert len(described) == 1
    d = described[0]
    print(f"describe vsc.gain_delta: name={d.name!r} type={d.type} description={d.description!r} "
          f"read_only={d.read_only} constraints={d.additional_constraints!r} "
          f"ranges={list(d.floating_point_range)}")
    assert d.name == "vsc.gain_delta"
    assert d.type == ParameterType.PARAMETER_DOUBLE

    plant = AsyncParameterClient(node, "quarter_car")
    assert services_ready(plant, run), run.diagnostics()
    plant_listed = ros.wait_future(plant.list_parameters()).result.names
    assert "sprung_mass_kg" in plant_listed, sorted(plant_listed)
    mass = ros.wait_future(plant.get_parameters(["sprung_mass_kg"])).values[0]
    assert param_value(mass) == value("quarter_car.yaml", "quarter_car", "sprung_mass_kg")

    assert run.popen.poll() is None, "the run ended during the parameter calls:\n" + run.diagnostics()
