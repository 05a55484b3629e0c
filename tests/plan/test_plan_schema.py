"""Plan validation through the schema (lss_core.plan): every bad plan names file, field and value."""

from __future__ import annotations

import copy

import pytest

from lss_core import defaults
from lss_core.errors import InputError
from lss_core.plan import parse_plan


def sequences(name):
    if name != "five":
        raise InputError("db", "sequence", name, "unknown assembly sequence")
    return ["truss_bay13"] * 5


def good():
    return {
        "plan": {
            "name": "p",
            "sequence": "five",
            "t_end": 10.0,
            "loads": [{"target": "newest", "frame": "tip", "force": 2.0, "start": 0.0, "end": 2.0}],
            "controller": {"enabled": True, "law": "pd_consensus", "gains": {"last": {"kd": 6.0}}},
            "swaps": [{"t": 1.0, "substructure": 3, "law": "dvf", "params": {"gain": 10.0}}],
        }
    }


def test_the_good_plan_parses_with_the_defaults_of_lss_core_defaults():
    plan = parse_plan(good(), "p.yaml", sequences)
    assert (plan.h, plan.rho_inf, plan.mass) == (defaults.H, defaults.RHO_INF, defaults.MASS)
    assert len(plan.stages) == 5 and plan.controller.params == {"last.kd": 6.0}
    assert plan.swaps[0].params == {"gain": 10.0} and plan.loads[0].end == 2.0
    bare = copy.deepcopy(good())
    del bare["plan"]["controller"]["law"]
    assert parse_plan(bare, "p.yaml", sequences).controller.law == defaults.CONTROL_LAW


def _set(path, value):
    def mutate(doc):
        node = doc["plan"]
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _delete(path):
    def mutate(doc):
        node = doc["plan"]
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


def _stages(stages):
    def mutate(doc):
        del doc["plan"]["sequence"]
        doc["plan"]["stages"] = stages

    return mutate


def _stage_end(rule, stages=None):
    def mutate(doc):
        doc["plan"]["stage_end"] = rule
        if stages is not None:
            _stages(stages)(doc)

    return mutate


BAD = [
    ("unknown-key", _set(("colour",), "red"), "plan.colour", "red"),
    ("unknown-load-key", _set(("loads", 0, "forse"), 1.0), "plan.loads[0].forse", 1.0),
    ("negative-h", _set(("h",), -0.01), "plan.h", -0.01),
    ("zero-h", _set(("h",), 0), "plan.h", 0),
    ("string-h", _set(("h",), "0.01"), "plan.h", "0.01"),
    ("h-above-t_end", _set(("h",), 20.0), "plan.h", 20.0),
    ("missing-t_end", _delete(("t_end",)), "plan.t_end", None),
    ("rho-above-1", _set(("rho_inf",), 1.5), "plan.rho_inf", 1.5),
    ("bad-mass", _set(("mass",), "diagonal"), "plan.mass", "diagonal"),
    ("bad-rule", _stage_end({"rule": "forever"}), "plan.stage_end.rule", "forever"),
    ("rule-missing", _stage_end({"duration": 3.0}), "plan.stage_end.rule", None),
    ("settled-negative-hold", _stage_end({"rule": "settled", "hold": -1.0}), "plan.stage_end.hold", -1.0),
    ("duration-zero", _stage_end({"rule": "duration", "duration": 0.0}), "plan.stage_end.duration", 0.0),
    ("duration-with-threshold", _stage_end({"rule": "duration", "threshold": 1e-3}), "plan.stage_end.threshold", 1e-3),
    (
        "rule-with-start-times",
        _stage_end({"rule": "duration", "duration": 5.0}, [{"type": "a"}, {"type": "a"}, {"type": "a", "start": 2.0}]),
        "plan.stage_end",
        {"rule": "duration", "duration": 5.0},
    ),
    ("bad-law", _set(("controller", "law"), "nope"), "plan.controller.law", "nope"),
    ("law-unknown-param", _set(("controller", "params"), {"zeta": 1.0}), "plan.controller.law", "pd_consensus"),
    ("bad-swap-law", _set(("swaps", 0, "law"), "nope"), "plan.swaps[0].law", "nope"),
    ("swap-param-of-another-law", _set(("swaps", 0, "params"), {"kp": 3.0}), "plan.swaps[0].law", "dvf"),
    ("swap-substructure-too-large", _set(("swaps", 0, "substructure"), 6), "plan.swaps[0].substructure", 6),
    (
        "bad-gain-position",
        _set(("controller", "gains"), {"tip": {"kp": 1.0}}),
        "plan.controller.gains.tip",
        {"kp": 1.0},
    ),
    ("string-gain", _set(("controller", "gains"), {"last": {"kp": "x"}}), "plan.controller.gains.last.kp", "x"),
    ("bool-enabled", _set(("controller", "enabled"), "yes"), "plan.controller.enabled", "yes"),
    ("load-target-word", _set(("loads", 0, "target"), "oldest"), "plan.loads[0].target", "oldest"),
    ("load-target-number", _set(("loads", 0, "target"), 6), "plan.loads[0].target", 6),
    ("load-frame", _set(("loads", 0, "frame"), "root"), "plan.loads[0].frame", "root"),
    ("load-end-before-start", _set(("loads", 0, "start"), 3.0), "plan.loads[0].end", 2.0),
    ("load-missing-force", _delete(("loads", 0, "force")), "plan.loads[0].force", None),
    ("nan-force", _set(("loads", 0, "force"), float("nan")), "plan.loads[0].force", float("nan")),
    ("unknown-sequence", _set(("sequence",), "ten"), "plan.sequence", "ten"),
    ("first-stage-late", _stages([{"type": "a", "start": 1.0}]), "plan.stages[0].start", 1.0),
    (
        "stages-go-back",
        _stages([{"type": "a"}, {"type": "a", "start": 3.0}, {"type": "a", "start": 2.0}]),
        "plan.stages[2].start",
        2.0,
    ),
    ("stage-without-type", _stages([{"start": 0.0}]), "plan.stages[0].type", None),
    ("both-sequence-and-stages", _set(("stages",), [{"type": "a"}]), "plan.sequence", "five"),
]


@pytest.mark.parametrize("case, mutate, field, value", BAD, ids=[c[0] for c in BAD])
def test_a_bad_plan_names_file_field_and_value(case, mutate, field, value):
    doc = good()
    mutate(doc)
    with pytest.raises(InputError) as err:
        parse_plan(doc, f"{case}.yaml", sequences)
    assert (err.value.source, err.value.field, repr(err.value.value)) == (f"{case}.yaml", field, repr(value))
    assert str(err.value).startswith(f"{case}.yaml: {field} = ")


def test_an_unknown_key_lists_the_allowed_ones():
    doc = good()
    doc["plan"]["loads"][0]["forse"] = 1.0
    with pytest.raises(InputError, match=r"unknown key; allowed fields here: target, frame, force"):
        parse_plan(doc, "p.yaml", sequences)


def test_an_unregistered_law_names_the_known_ones():
    doc = good()
    doc["plan"]["controller"]["law"] = "nope"
    with pytest.raises(InputError, match=r"not registered \(known: .*pd_consensus"):
        parse_plan(doc, "p.yaml", sequences)


@pytest.mark.parametrize("data", [None, [], "plan", {"plann": {}}])
def test_a_file_without_the_root_key_plan(data):
    with pytest.raises(InputError) as err:
        parse_plan(data, "p.yaml", sequences)
    assert err.value.field == "plan" and err.value.value is None


def test_an_unknown_root_key():
    doc = good()
    doc["plans"] = {}
    with pytest.raises(InputError) as err:
        parse_plan(doc, "p.yaml", sequences)
    assert (err.value.field, err.value.value) == ("plans", {})


def test_overrides_are_checked_as_command_line_input():
    plan = parse_plan(good(), "p.yaml", sequences)
    with pytest.raises(InputError) as err:
        plan.with_overrides(h=-1.0)
    assert (err.value.source, err.value.field, err.value.value) == ("command line", "plan.h", -1.0)
    assert plan.with_overrides(h=0.02).h == 0.02
