"""The controller node's law parameters are the plan's: declared by the law, read-only, an override refused."""

import pytest
from rclpy.parameter import Parameter

from lss_core.database import open_database
from lss_core.plan import parse_plan
from lss_core.resolved_plan import write_resolved_plan

PLAN = {
    "plan": {
        "name": "two",
        "stages": [{"type": "truss_bay13"}, {"type": "truss_bay13", "start": 0.5}],
        "t_end": 1.0,
        "controller": {"enabled": True, "law": "pd_consensus", "gains": {"last": {"kd": 7.5}}},
    }
}


@pytest.fixture()
def resolved(tmp_path, isolated_db):
    open_database(isolated_db, create=True)
    return write_resolved_plan(parse_plan(PLAN, "two.yaml"), tmp_path)


def _controller(context, resolved, *extra):
    from controller_nodes.controller_node import ControllerNode

    overrides = [
        Parameter("substructure", value=2),
        Parameter("plan_file", value=str(resolved.path)),
        Parameter("plan_hash", value=resolved.sha256),
        *extra,
    ]
    return ControllerNode("controller_2", context=context, parameter_overrides=overrides)


def test_ros2_param_get_shows_the_plans_law_and_its_parameters_read_only(context, resolved):
    node = _controller(context, resolved)
    try:
        assert node.get_parameter("law").value == "pd_consensus"
        assert node.get_parameter("pd_consensus.last.kd").value == 7.5
        assert node.get_parameter("pd_consensus.first.kd").value == 5.0  # the law's default, as the plan has it
        assert node.law.parameters["last.kd"] == 7.5 and node.sync is not None
        desc = node.describe_parameter("pd_consensus.last.kd")
        assert desc.read_only and "N s/m" in desc.description
        assert not node.has_parameter("gains.last.kd") and not node.has_parameter("law_params")
        [result] = node.set_parameters([Parameter("pd_consensus.last.kd", value=9.0)])
        assert not result.successful and node.get_parameter("pd_consensus.last.kd").value == 7.5
    finally:
        node.destroy_node()


def test_an_override_of_a_law_parameter_is_refused_naming_the_plan_file(context, resolved):
    with pytest.raises(ValueError) as err:
        _controller(context, resolved, Parameter("pd_consensus.last.kd", value=9.0))
    text = str(err.value)
    assert "pd_consensus.last.kd = 9.0" in text and str(resolved.path) in text and "7.5" in text
