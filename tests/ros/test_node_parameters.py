"""Node parameters: declared with descriptors, checked, and refused at run time when they cannot take effect."""

import pytest
from rclpy.parameter import Parameter

from lss_ros.node_parameters import ParameterSpec, declare_parameters

SPECS = (
    ParameterSpec("h", 0.01, "time step, s", low=1e-6, high=1.0),
    ParameterSpec("policy", "hold_last", "what a missing command becomes", choices=("hold_last", "zero")),
)


@pytest.fixture()
def node():
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    n = rclpy.create_node("param_test", context=ctx)
    yield n
    n.destroy_node()
    ctx.try_shutdown()


def test_values_are_declared_with_their_description_and_range(node):
    values = declare_parameters(node, SPECS)
    assert values == {"h": 0.01, "policy": "hold_last"}
    desc = node.describe_parameter("h")
    assert desc.description == "time step, s" and desc.read_only
    assert desc.floating_point_range[0].from_value == 1e-6 and desc.floating_point_range[0].to_value == 1.0


def test_a_parameter_the_node_reads_once_cannot_be_set_while_it_runs(node):
    """`ros2 param set /lss/plant h 0.02` must fail instead of reporting a success that changes nothing."""
    declare_parameters(node, SPECS)
    [result] = node.set_parameters([Parameter("h", value=0.02)])
    assert not result.successful and node.get_parameter("h").value == 0.01


def test_a_bad_initial_value_names_the_node_the_parameter_and_the_value():
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        n = rclpy.create_node("param_bad", context=ctx, parameter_overrides=[Parameter("h", value=5.0)])
        with pytest.raises(ValueError, match=r"param_bad: parameter h = 5\.0: must be <= 1\.0"):
            declare_parameters(n, SPECS)
        n.destroy_node()
    finally:
        ctx.try_shutdown()
