"""Gains are finite, non-negative and bounded (issue 12 item 10), in plans, swaps and law switches."""

from __future__ import annotations

import pytest

from lss_core.control.base import MAX_GAIN
from lss_core.control.registry import create_law, law_class
from lss_core.errors import InputError
from lss_core.plan import parse_plan, parse_swap


def plan_doc(controller=None, swaps=()):
    return {
        "plan": {
            "name": "p",
            "stages": [{"type": "truss_bay13"}, {"type": "truss_bay13"}],
            "t_end": 1.0,
            "controller": controller or {"enabled": True},
            "swaps": list(swaps),
        }
    }


@pytest.mark.parametrize(
    "controller, swaps, field, value",
    [
        ({"enabled": True, "params": {"kp": -50.0}}, (), "plan.controller.params.kp", -50.0),
        ({"enabled": True, "params": {"last.kd": 1e300}}, (), "plan.controller.params.last.kd", 1e300),
        ({"enabled": True, "gains": {"last": {"kd": -1.0}}}, (), "plan.controller.gains.last.kd", -1.0),
        ({"enabled": True, "gains": {"first": {"kc": 2 * MAX_GAIN}}}, (), "plan.controller.gains.first.kc", 2e6),
        (
            None,
            ({"t": 0.5, "substructure": 1, "law": "dvf", "params": {"gain": -1e300}},),
            "plan.swaps[0].params.gain",
            -1e300,
        ),
    ],
)
def test_a_plan_refuses_negative_and_huge_gains_by_field(controller, swaps, field, value):
    with pytest.raises(InputError) as err:
        parse_plan(plan_doc(controller, swaps), "p.yaml")
    assert (err.value.field, err.value.value) == (field, value)


def test_gains_at_the_bounds_are_accepted():
    doc = plan_doc({"enabled": True, "params": {"kp": 0.0, "last.kd": MAX_GAIN}})
    assert parse_plan(doc, "p.yaml").controller.params == {"kp": 0.0, "last.kd": MAX_GAIN}


@pytest.mark.parametrize(
    "law, params", [("pd_consensus", {"kp": -50.0}), ("pd_local", {"kd": 1e300}), ("dvf", {"gain": -1e300})]
)
def test_creating_a_law_with_a_bad_gain_fails(law, params):
    """The path of switch_law and of the controller nodes: create_law refuses the value."""
    with pytest.raises(ValueError, match=r"must be in \[0, 1e\+06\]"):
        create_law(law, params)


def test_a_command_line_swap_with_a_negative_gain_is_refused():
    with pytest.raises(InputError) as err:
        parse_swap("1:1:dvf:gain=-5", 2)
    assert err.value.field == "swap.law" and "must be in [0, 1e+06]" in err.value.reason


def test_every_builtin_gain_default_is_within_its_bounds():
    for name in ("pd_consensus", "pd_local", "dvf"):
        cls = law_class(name)
        for key, (default, _) in cls.PARAMETERS.items():
            low, high = cls.bounds(key)
            assert low <= default <= high, (name, key)
