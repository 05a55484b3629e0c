"""The lss_msgs interfaces (msgs_config/) as built and installed in this interpreter.

Pins the field names and types of every message and service to the spec,
checks a CDR round trip with rclpy.serialization, the RIHS01 type hash the
package installs, and talks over DDS between two nodes of one process
(pub/sub, a latched AssemblyState, a service call).

lss_msgs must be installed in the running interpreter: `tools/build_msgs.sh
VENV` (pip) or `source ros2_ws/install/setup.bash` (colcon).  DDS stays on
loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST); the domain is
$ROS_DOMAIN_ID, or one in 150-200 picked from the process id when unset.
"""

from __future__ import annotations

import importlib
import json
import os
import re
import time
from pathlib import Path

import pytest

MISSING_HINT = (
    "lss_msgs is not importable in this interpreter ({err}). Build and install it "
    "with `tools/build_msgs.sh VENV` (see msgs_config/pyproject.toml), or source "
    "ros2_ws/install/setup.bash after `colcon build` (see ros2_ws/README.md)."
)

# The spec, in .msg syntax: (field, type) in declaration order.
MESSAGES = {
    "SubstructureMeasurement": [
        ("header", "std_msgs/Header"),
        ("stage", "uint32"),
        ("substructure", "uint32"),
        ("step", "uint64"),
        ("y", "float64"),
        ("ydot", "float64"),
        ("tip_z", "float64"),
        ("tip_zdot", "float64"),
        ("mac", "uint8[16]"),
    ],
    "ControlCommand": [
        ("header", "std_msgs/Header"),
        ("substructure", "uint32"),
        ("step", "uint64"),
        ("u", "float64"),
        ("law", "string"),
        ("mac", "uint8[16]"),
    ],
    "SubstructureInfo": [
        ("index", "uint32"),
        ("type_name", "string"),
        ("neighbours", "uint32[]"),
        ("x_offset", "float64"),
        ("attached_at", "float64"),
    ],
    "AssemblyState": [
        ("header", "std_msgs/Header"),
        ("stage", "uint32"),
        ("substructures", "lss_msgs/SubstructureInfo[]"),
        ("stage_started_at", "float64"),
        ("plan", "string"),
        ("finished", "bool"),
        ("plan_hash", "string"),
        ("mac", "uint8[16]"),
    ],
    "StepAck": [
        ("header", "std_msgs/Header"),
        ("step", "uint64"),
        ("finish", "bool"),
        ("mac", "uint8[16]"),
    ],
    "PlantStep": [
        ("header", "std_msgs/Header"),
        ("step", "uint64"),
        ("stage", "uint32"),
        ("y", "float64[]"),
        ("ydot", "float64[]"),
        ("tip_z", "float64[]"),
        ("u_applied", "float64[]"),
        ("laws", "string[]"),
        ("law_index", "uint16[]"),
        ("mac", "uint8[16]"),
    ],
    "ControlCommandBatch": [
        ("header", "std_msgs/Header"),
        ("host", "string"),
        ("hosted", "uint32[]"),
        ("substructure", "uint32[]"),
        ("step", "uint64[]"),
        ("u", "float64[]"),
        ("law", "string[]"),
        ("mac", "uint8[16]"),
    ],
    "ControllerHostAnnouncement": [
        ("node", "string"),
        ("substructures", "string"),
        ("served", "uint32[]"),
        ("incarnation", "uint64"),
        ("mac", "uint8[16]"),
    ],
}
#: The messages the lockstep path sends as bytes: each has a field table in lss_ros.message_layouts.
LOCKSTEP = ["ControlCommand", "ControlCommandBatch", "PlantStep", "StepAck", "SubstructureMeasurement"]

SERVICES = {
    "AppendSubstructure": (
        [
            ("type_name", "string"),
            ("stage", "uint32"),
            ("nonce", "uint64"),
            ("issued_ns", "int64"),
            ("mac", "uint8[16]"),
        ],
        [("ok", "bool"), ("message", "string"), ("stage", "uint32"), ("step", "uint64"), ("mac", "uint8[16]")],
    ),
    "ManagerControl": (
        [("command", "string"), ("nonce", "uint64"), ("issued_ns", "int64"), ("mac", "uint8[16]")],
        [("ok", "bool"), ("message", "string"), ("mac", "uint8[16]")],
    ),
    "SwitchControlLaw": (
        [
            ("substructure", "uint32"),
            ("law", "string"),
            ("param_names", "string[]"),
            ("param_values", "float64[]"),
            ("strictness", "int32"),
            ("timeout", "builtin_interfaces/Duration"),
            ("at_step", "uint64"),
            ("nonce", "uint64"),
            ("issued_ns", "int64"),
            ("mac", "uint8[16]"),
        ],
        [("ok", "bool"), ("message", "string"), ("effective_step", "uint64"), ("mac", "uint8[16]")],
    ),
    "LoadController": (
        [
            ("node_name", "string"),
            ("node_namespace", "string"),
            ("parameters", "rcl_interfaces/Parameter[]"),
            ("run_id", "string"),
            ("incarnation", "uint64"),
            ("nonce", "uint64"),
            ("issued_ns", "int64"),
            ("mac", "uint8[16]"),
        ],
        [
            ("success", "bool"),
            ("error_message", "string"),
            ("full_node_name", "string"),
            ("unique_id", "uint64"),
            ("mac", "uint8[16]"),
        ],
    ),
    "UnloadController": (
        [("unique_id", "uint64"), ("nonce", "uint64"), ("issued_ns", "int64"), ("mac", "uint8[16]")],
        [("success", "bool"), ("error_message", "string"), ("mac", "uint8[16]")],
    ),
    "ListControllers": (
        [
            ("run_id", "string"),
            ("incarnation", "uint64"),
            ("nonce", "uint64"),
            ("issued_ns", "int64"),
            ("mac", "uint8[16]"),
        ],
        [
            ("success", "bool"),
            ("error_message", "string"),
            ("full_node_names", "string[]"),
            ("unique_ids", "uint64[]"),
            ("substructures", "uint32[]"),
            ("incarnation", "uint64"),
            ("mac", "uint8[16]"),
        ],
    ),
}

# .msg names -> the names get_fields_and_field_types() reports.
_IDL_NAMES = {"float64": "double", "float32": "float", "bool": "boolean"}


def _idl_type(msg_type: str) -> str:
    if msg_type.endswith("[]"):
        return f"sequence<{_idl_type(msg_type[:-2])}>"
    return _IDL_NAMES.get(msg_type, msg_type)


def _import(module: str):
    try:
        return importlib.import_module(module)
    except ImportError as err:
        error = err
    pytest.fail(MISSING_HINT.format(err=error), pytrace=False)


@pytest.fixture(scope="module")
def msg():
    return _import("lss_msgs.msg")


@pytest.fixture(scope="module")
def srv():
    return _import("lss_msgs.srv")


@pytest.fixture(scope="module")
def share_dir() -> Path:
    """share/lss_msgs of the install prefix the imported lss_msgs comes from."""
    package = _import("lss_msgs")
    # PREFIX/lib/pythonX.Y/site-packages/lss_msgs/__init__.py
    share = Path(package.__file__).resolve().parents[4] / "share" / "lss_msgs"
    assert (share / "package.xml").is_file(), f"no package.xml in {share}"
    return share


@pytest.fixture(scope="module")
def ros_context():
    """A private rclpy context on loopback, in $ROS_DOMAIN_ID (or 150-200)."""
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST", (
        "refusing to start DDS off loopback: set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
    )
    _import("lss_msgs.msg")
    import rclpy

    domain_id = int(os.environ.get("ROS_DOMAIN_ID", 150 + os.getpid() % 51))
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)


def _spin_until(executor, done, timeout_s: float = 10.0, tick=None) -> bool:
    deadline = time.monotonic() + timeout_s
    while not done() and time.monotonic() < deadline:
        if tick is not None:
            tick()
        executor.spin_once(timeout_sec=0.05)
    return done()


@pytest.mark.parametrize("name", sorted(MESSAGES))
def test_message_fields_match_the_spec(msg, name):
    fields = getattr(msg, name).get_fields_and_field_types()
    expected = {field: _idl_type(t) for field, t in MESSAGES[name]}
    assert list(fields.items()) == list(expected.items())


@pytest.mark.parametrize("name", sorted(SERVICES))
def test_service_fields_match_the_spec(srv, name):
    request, response = SERVICES[name]
    service = getattr(srv, name)
    for part, spec in ((service.Request, request), (service.Response, response)):
        expected = {field: _idl_type(t) for field, t in spec}
        assert list(part.get_fields_and_field_types().items()) == list(expected.items())


@pytest.mark.parametrize("name", LOCKSTEP)
def test_every_lockstep_field_table_is_its_message(msg, name):
    """lss_ros.message_layouts' table of a lockstep message has the .msg's fields: the same names and
    types in the same order. A field added to the .msg and not to the table (or the other way) fails
    here, before any byte goes wrong."""
    from lss_ros import message_layouts

    table, cls = message_layouts.LOCKSTEP[name], getattr(msg, name)
    assert sorted(message_layouts.LOCKSTEP) == sorted(LOCKSTEP)
    assert table.type_name == f"lss_msgs/msg/{name}" == message_layouts.type_name_of(cls)
    assert list(table.fields) == list(message_layouts.layout_of(cls).fields)
    assert [tuple(f) for f in table.fields] == MESSAGES[name]


def test_a_table_that_is_not_a_lockstep_message_is_refused():
    from lss_ros import message_layouts

    layout = message_layouts.Layout
    with pytest.raises(ValueError, match="ends with uint8"):
        layout("x/msg/A", [("header", "std_msgs/Header"), ("step", "uint64")]).lockstep_parts()
    with pytest.raises(ValueError, match="nested message"):
        layout(
            "x/msg/B", [("header", "std_msgs/Header"), ("t", "builtin_interfaces/Time"), ("mac", "uint8[16]")]
        ).lockstep_parts()
    with pytest.raises(ValueError, match="repeats"):
        layout("x/msg/C", [("a", "uint8"), ("a", "uint16")])
    fixed, rest = message_layouts.PLANT_STEP.lockstep_parts()
    assert [f.name for f in fixed] == ["step", "stage"] and rest[0].name == "y"


def test_switch_control_law_has_the_strictness_constants(srv):
    request = srv.SwitchControlLaw.Request
    assert (request.BEST_EFFORT, request.STRICT) == (1, 2)


def test_every_interface_file_is_installed_with_config_and_launch(share_dir):
    for name in MESSAGES:
        assert (share_dir / "msg" / f"{name}.msg").is_file()
    for name in SERVICES:
        assert (share_dir / "srv" / f"{name}.srv").is_file()
    assert (share_dir / "config" / "substructures.yaml").is_file()
    assert (share_dir / "launch").is_dir()


def test_assembly_state_survives_a_cdr_round_trip(msg):
    from rclpy.serialization import deserialize_message, serialize_message

    state = msg.AssemblyState(stage=2, stage_started_at=12.5, plan="c5", finished=False)
    state.header.stamp.sec, state.header.stamp.nanosec = 12, 500_000_000
    state.substructures = [
        msg.SubstructureInfo(index=1, type_name="truss_bay13", neighbours=[2], x_offset=0.0),
        msg.SubstructureInfo(index=2, type_name="truss_bay13", neighbours=[1], x_offset=19.5, attached_at=12.5),
    ]
    data = serialize_message(state)
    assert data[:4] == b"\x00\x01\x00\x00"  # CDR little-endian encapsulation header
    assert deserialize_message(data, msg.AssemblyState) == state


def test_measurement_survives_a_cdr_round_trip(msg):
    from rclpy.serialization import deserialize_message, serialize_message

    m = msg.SubstructureMeasurement(stage=3, substructure=2, step=2**40, y=1e-3, ydot=-2e-3, tip_z=4e-3, tip_zdot=-5e-3)
    assert deserialize_message(serialize_message(m), msg.SubstructureMeasurement) == m


@pytest.mark.parametrize("name", sorted(MESSAGES))
def test_the_installed_type_description_has_a_rihs01_hash(share_dir, name):
    description = json.loads((share_dir / "msg" / f"{name}.json").read_text())
    own = description["type_hashes"][0]
    assert own["type_name"] == f"lss_msgs/msg/{name}"
    assert re.fullmatch(r"RIHS01_[0-9a-f]{64}", own["hash_string"])


def test_measurements_go_from_one_node_to_another(msg, share_dir, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    plant = Node("lss_msgs_test_plant", context=ros_context)
    controller = Node("lss_msgs_test_controller", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        topic = f"lss_msgs_test_{os.getpid()}/measurement"
        received = []
        controller.create_subscription(msg.SubstructureMeasurement, topic, received.append, 10)
        publisher = plant.create_publisher(msg.SubstructureMeasurement, topic, 10)
        for node in (plant, controller):
            executor.add_node(node)
        sent = msg.SubstructureMeasurement(stage=1, substructure=1, step=7, y=0.25, tip_zdot=-1.5)

        assert _spin_until(executor, lambda: received, tick=lambda: publisher.publish(sent)), (
            "no SubstructureMeasurement arrived within 10 s"
        )
        assert received[0] == sent

        # The RIHS01 hash DDS announces is the one in the installed .json.
        endpoints = controller.get_publishers_info_by_topic(topic)
        description = json.loads((share_dir / "msg" / "SubstructureMeasurement.json").read_text())
        assert str(endpoints[0].topic_type_hash) == description["type_hashes"][0]["hash_string"]
    finally:
        executor.shutdown()
        plant.destroy_node()
        controller.destroy_node()


def test_a_late_subscriber_gets_the_latched_assembly_state(msg, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    manager = Node("lss_msgs_test_manager", context=ros_context)
    late = Node("lss_msgs_test_late", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        topic = f"lss_msgs_test_{os.getpid()}/assembly_state"
        state = msg.AssemblyState(stage=1, plan="c5", finished=True)
        state.substructures = [msg.SubstructureInfo(index=1, type_name="truss_bay13")]
        manager.create_publisher(msg.AssemblyState, topic, latched).publish(state)
        received = []
        late.create_subscription(msg.AssemblyState, topic, received.append, latched)
        for node in (manager, late):
            executor.add_node(node)

        assert _spin_until(executor, lambda: received), "latched AssemblyState not delivered"
        assert received[0] == state
    finally:
        executor.shutdown()
        manager.destroy_node()
        late.destroy_node()


def test_append_substructure_is_answered_across_nodes(srv, ros_context):
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node

    def append(request, response):
        response.ok = request.type_name == "truss_bay13"
        response.message = f"attached {request.type_name}"
        response.stage, response.step = 2, 1234
        return response

    manager = Node("lss_msgs_test_assembly_manager", context=ros_context)
    operator = Node("lss_msgs_test_operator", context=ros_context)
    executor = SingleThreadedExecutor(context=ros_context)
    try:
        name = f"lss_msgs_test_{os.getpid()}/append_substructure"
        manager.create_service(srv.AppendSubstructure, name, append)
        client = operator.create_client(srv.AppendSubstructure, name)
        for node in (manager, operator):
            executor.add_node(node)
        assert _spin_until(executor, client.service_is_ready), "service not discovered in 10 s"

        future = client.call_async(srv.AppendSubstructure.Request(type_name="truss_bay13"))
        assert _spin_until(executor, future.done), "no response in 10 s"
        response = future.result()
        assert (response.ok, response.stage, response.step) == (True, 2, 1234)
        assert response.message == "attached truss_bay13"
    finally:
        executor.shutdown()
        manager.destroy_node()
        operator.destroy_node()
