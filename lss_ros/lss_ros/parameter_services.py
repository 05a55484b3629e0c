"""The parameter services of a node whose parameters are all read-only: the reading ones only.

rclpy's :class:`~rclpy.parameter_service.ParameterService` gives every node six services (twelve DDS
endpoints). In one process, Fast DDS matches each endpoint it creates against every endpoint of its
participant and of every other participant it knows (copying each one's proxy data), so the cost of a
node grows with the endpoints already there: 500 controller nodes of a host took 29.6 s to create with
the six services against 9.2 s with ``get_parameters`` and ``list_parameters`` only (4 other processes on
the domain; docs/benchmarks.md). A node whose parameters are read-only needs none of the three ``set``
services, and ``ros2 param get``, ``ros2 param list`` and ``ros2 param dump`` use only the two kept here.
"""

from __future__ import annotations

import weakref

from rcl_interfaces.srv import DescribeParameters, GetParameters, GetParameterTypes, ListParameters
from rclpy.parameter_service import ParameterService
from rclpy.qos import qos_profile_parameters

#: The reading services, by the name rclpy gives them: (service type, ParameterService's callback for it).
READ_SERVICES = {
    "get_parameters": (GetParameters, "_get_parameters_callback"),
    "list_parameters": (ListParameters, "_list_parameters_callback"),
    "describe_parameters": (DescribeParameters, "_describe_parameters_callback"),
    "get_parameter_types": (GetParameterTypes, "_get_parameter_types_callback"),
}
#: What a hosted controller node serves: what ``ros2 param get``, ``list`` and ``dump`` call.
HOSTED_CONTROLLER_SERVICES = ("get_parameters", "list_parameters")


class ReadParameterService(ParameterService):
    """``services`` (names in :data:`READ_SERVICES`) of ``node``, answered as rclpy answers them.

    Create the node with ``start_parameter_services=False``. The answers are rclpy's own: this class
    is a :class:`ParameterService` that creates fewer services. It does not call
    ``ParameterService.__init__`` (which creates all six) and so sets the node reference that rclpy's
    callbacks read (``_node_weak_ref``, rclpy 7.x); tests/ros/test_parameter_services.py checks the
    answers against a node with rclpy's full set.
    """

    def __init__(self, node, services=HOSTED_CONTROLLER_SERVICES) -> None:
        unknown = [s for s in services if s not in READ_SERVICES]
        if unknown:
            raise ValueError(f"unknown parameter service(s) {unknown}: one of {sorted(READ_SERVICES)}")
        self._node_weak_ref = weakref.ref(node)
        for name in services:
            srv_type, callback = READ_SERVICES[name]
            node.create_service(
                srv_type, f"{node.get_name()}/{name}", getattr(self, callback), qos_profile=qos_profile_parameters
            )
