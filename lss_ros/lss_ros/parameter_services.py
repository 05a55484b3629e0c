"""The parameter services of a node whose parameters are all read-only: the reading ones only.

rclpy's :class:`~rclpy.parameter_service.ParameterService` gives every node six services (twelve DDS
endpoints). Fast DDS pays for every pair of a writer and a reader in two different participants on the
domain, whatever their topics: each endpoint a participant discovers is checked against a copy of every
endpoint of the other kind it has. With 1000 controller nodes in two hosts the pairs grow with the square
of the endpoints per node, and start-up with them (docs/benchmarks.md, "Start-up that scales", gives
what each service costs at km1000).

A node whose parameters are read-only needs none of the three ``set`` services. A hosted controller node
serves :data:`HOSTED_CONTROLLER_SERVICES` (what ``ros2 param get`` calls); its host's
``node_parameter_services`` parameter adds ``list_parameters`` (``ros2 param list`` and ``dump``) for a
run that wants them.
"""

from __future__ import annotations

import weakref

from rcl_interfaces.srv import DescribeParameters, GetParameters, GetParameterTypes, ListParameters
from rclpy.parameter_service import ParameterService
from rclpy.qos import qos_profile_parameters

from lss_ros.node_parameters import parse_check

#: The reading services, by the name rclpy gives them: (service type, ParameterService's callback for it).
READ_SERVICES = {
    "get_parameters": (GetParameters, "_get_parameters_callback"),
    "list_parameters": (ListParameters, "_list_parameters_callback"),
    "describe_parameters": (DescribeParameters, "_describe_parameters_callback"),
    "get_parameter_types": (GetParameterTypes, "_get_parameter_types_callback"),
}
#: What a hosted controller node serves unless its host says otherwise: what ``ros2 param get`` calls.
HOSTED_CONTROLLER_SERVICES = ("get_parameters",)
#: What a host's ``node_parameter_services`` may name: ``ros2 param get``, and ``list`` and ``dump`` too.
HOSTED_SERVICE_CHOICES = ("get_parameters", "list_parameters")


def parse_services(text: str) -> tuple[str, ...]:
    """``"get_parameters,list_parameters"`` -> the service names, in :data:`HOSTED_SERVICE_CHOICES` order.

    Raises ValueError naming the value for an unknown name, or for a list without ``get_parameters``.
    """
    names = {part.strip() for part in text.split(",") if part.strip()}
    unknown = sorted(names - set(HOSTED_SERVICE_CHOICES))
    if unknown:
        raise ValueError(f"{text!r}: unknown service(s) {unknown}, choose from {', '.join(HOSTED_SERVICE_CHOICES)}")
    if "get_parameters" not in names:
        raise ValueError(f"{text!r}: must name get_parameters (ros2 param get)")
    return tuple(name for name in HOSTED_SERVICE_CHOICES if name in names)


#: A parameter check (:class:`lss_ros.node_parameters.ParameterSpec`): the error of :func:`parse_services`.
services_problem = parse_check(parse_services)


class ReadParameterService(ParameterService):
    """``services`` (names in :data:`READ_SERVICES`) of ``node``, answered as rclpy answers them.

    Create the node with ``start_parameter_services=False``. The answers are rclpy's own: this class
    is a :class:`ParameterService` that creates fewer services. It does not call
    ``ParameterService.__init__`` (which creates all six) and so sets the node reference that rclpy's
    callbacks read (``_node_weak_ref``, rclpy 7.x); tests/ros/test_parameter_services.py checks the
    answers against a node with rclpy's full set.
    """

    def __init__(self, node, services=HOSTED_CONTROLLER_SERVICES) -> None:
        """``services``: names in :data:`READ_SERVICES` (a controller host passes its
        ``node_parameter_services``)."""
        unknown = [s for s in services if s not in READ_SERVICES]
        if unknown:
            raise ValueError(f"unknown parameter service(s) {unknown}: one of {sorted(READ_SERVICES)}")
        self._node_weak_ref = weakref.ref(node)
        for name in services:
            srv_type, callback = READ_SERVICES[name]
            node.create_service(
                srv_type, f"{node.get_name()}/{name}", getattr(self, callback), qos_profile=qos_profile_parameters
            )
