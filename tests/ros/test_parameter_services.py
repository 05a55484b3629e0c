"""A hosted controller node serves the reading parameter services its host names (get_parameters unless told),
and they answer as rclpy's own do."""

import re

import pytest
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import Parameter

from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.database import open_database
from lss_core.plan import parse_plan
from lss_core.resolved_plan import write_resolved_plan

VALUES = {"law": "pd_consensus", "pd_consensus.last.kd": 7.5, "pd_consensus.first.kp": 2.0, "substructure": 4}


def _node(context, name, reading_only):
    from rclpy.node import Node

    from lss_ros.parameter_services import ReadParameterService

    node = Node(name, namespace="/lss", context=context, start_parameter_services=not reading_only)
    for key, value in VALUES.items():
        node.declare_parameter(key, value, ParameterDescriptor(read_only=True))
    if reading_only:
        ReadParameterService(node, services=("get_parameters", "list_parameters"))
    return node


def _call(executor, client_node, srv_type, service, request):
    client = client_node.create_client(srv_type, service)
    assert client.wait_for_service(timeout_sec=10.0), service
    future = client.call_async(request)
    executor.spin_until_future_complete(future, timeout_sec=10.0)
    assert future.done(), service
    return future.result()


def test_get_and_list_answer_as_rclpys_parameter_service(context):
    from rclpy.executors import SingleThreadedExecutor

    full, reading, caller = (
        _node(context, "full_params", False),
        _node(context, "reading_params", True),
        _node(context, "caller", False),
    )
    executor = SingleThreadedExecutor(context=context)
    for n in (full, reading, caller):
        executor.add_node(n)
    try:
        requests = [
            (GetParameters, "get_parameters", GetParameters.Request(names=["pd_consensus.last.kd", "law", "nope"])),
            (ListParameters, "list_parameters", ListParameters.Request()),
            (ListParameters, "list_parameters", ListParameters.Request(prefixes=["pd_consensus"], depth=1)),
        ]
        for srv_type, service, request in requests:
            want = _call(executor, caller, srv_type, f"/lss/full_params/{service}", request)
            got = _call(executor, caller, srv_type, f"/lss/reading_params/{service}", request)
            assert got == want, service
        request = GetParameters.Request(names=["pd_consensus.last.kd", "law"])
        got = _call(executor, caller, GetParameters, "/lss/reading_params/get_parameters", request)
        assert got.values[0].double_value == 7.5 and got.values[1].string_value == "pd_consensus"
        with pytest.raises(ValueError, match="set_parameters"):
            from lss_ros.parameter_services import ReadParameterService

            ReadParameterService(caller, services=("set_parameters",))
    finally:
        executor.shutdown()
        for n in (full, reading, caller):
            n.destroy_node()


def _hosted_services(context, tmp_path, isolated_db, monkeypatch, host_overrides=()):
    """The services of controller 2 in a host made with ``host_overrides``, and of controller 1 in no host."""
    from controller_nodes.controller_node import ControllerNode
    from controller_nodes.host import ControllerHost

    monkeypatch.setenv(KEY_FILE_ENV, str(RunKey.generate().write(tmp_path / "run.key")))
    open_database(isolated_db, create=True)
    plan = {"plan": {"name": "two", "t_end": 1.0, "stages": [{"type": "truss_bay13"}] * 2}}
    resolved = write_resolved_plan(parse_plan(plan, "two.yaml"), tmp_path)
    host = ControllerHost(node_name="host_under_test", context=context, parameter_overrides=list(host_overrides))
    overrides = [
        Parameter("substructure", value=2),
        Parameter("plan_file", value=str(resolved.path)),
        Parameter("plan_hash", value=resolved.sha256),
    ]
    node = ControllerNode(
        "controller_2", subscribe_measurements=False, host=host, context=context, parameter_overrides=overrides
    )
    own = ControllerNode(
        "controller_1", context=context, parameter_overrides=[*overrides[1:], Parameter("substructure", value=1)]
    )
    try:
        hosted = {name for name, _ in node.get_service_names_and_types_by_node("controller_2", "/lss")}
        alone = {name for name, _ in own.get_service_names_and_types_by_node("controller_1", "/lss")}
        assert node.get_parameter("law").value == own.get_parameter("law").value
        return hosted, alone
    finally:
        for n in (node, own, host):
            n.destroy_node()


def test_a_hosted_controller_serves_get_parameters_and_switch_law(context, tmp_path, isolated_db, monkeypatch):
    hosted, alone = _hosted_services(context, tmp_path, isolated_db, monkeypatch)
    assert hosted == {"/lss/controller_2/get_parameters", "/lss/controller_2/switch_law"}
    # A controller in a process of its own keeps rclpy's six.
    assert "/lss/controller_1/set_parameters" in alone and len(alone) >= 7


def test_a_host_told_so_gives_its_nodes_list_parameters(context, tmp_path, isolated_db, monkeypatch):
    wanted = Parameter("node_parameter_services", value="list_parameters, get_parameters")
    hosted, _ = _hosted_services(context, tmp_path, isolated_db, monkeypatch, [wanted])
    assert hosted == {
        "/lss/controller_2/get_parameters",
        "/lss/controller_2/list_parameters",
        "/lss/controller_2/switch_law",
    }


@pytest.mark.parametrize(
    ("text", "error"),
    [
        ("list_parameters", "must name get_parameters"),
        ("get_parameters,set_parameters", "unknown service(s) ['set_parameters']"),
        ("", "must name get_parameters"),
    ],
)
def test_node_parameter_services_refuses_what_a_hosted_node_cannot_serve(text, error):
    from lss_ros.parameter_services import parse_services, services_problem

    with pytest.raises(ValueError, match=re.escape(error)):
        parse_services(text)
    assert repr(text) in services_problem(text)


def test_node_parameter_services_keeps_a_fixed_order():
    from lss_ros.parameter_services import parse_services

    assert parse_services(" list_parameters ,get_parameters,get_parameters") == ("get_parameters", "list_parameters")
