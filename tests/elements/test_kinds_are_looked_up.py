"""Outside the kinds' own modules no code compares a substructure kind with a name (issue 20 item 4).

A comparison such as ``model.kind == "truss"`` is where a new kind would
have to be added by hand; the registry (:mod:`lss_core.elements`) is the
one place that knows the kinds.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lss_core.elements import element_kind, joint_rule, kind_of, registered_kinds, seed_forms

REPO = Path(__file__).resolve().parents[2]
SOURCES = ("lss_core/lss_core", "sim_node/sim_node", "controller_nodes/controller_nodes", "lss_ros", "lss_tools")
#: The kinds' own modules: they say what their kind is called.
OWN = ("lss_core/lss_core/elements/",)
NAMES = "truss|plate|panel|bay_truss"
COMPARISON = re.compile(rf"""(==|!=|\bin)\s*[(\[{{]?\s*["']({NAMES})["']|["']({NAMES})["']\s*(==|!=)""")


def test_no_module_compares_a_kind_with_a_kind_name():
    found = []
    for root in SOURCES:
        for path in sorted((REPO / root).rglob("*.py")):
            rel = path.relative_to(REPO).as_posix()
            if rel.startswith(OWN):
                continue
            for n, line in enumerate(path.read_text().splitlines(), 1):
                if COMPARISON.search(line):
                    found.append(f"{rel}:{n}: {line.strip()}")
    assert found == []


def test_the_pattern_finds_the_comparisons_it_is_meant_to():
    for line in (
        'if model.kind == "truss":',
        "if kinds == ('truss', 'plate'):",
        '"plate" != kind',
        'k in ("bay_truss",)',
    ):
        assert COMPARISON.search(line), line
    assert not COMPARISON.search('if kind == "array":')


def test_the_built_in_kinds_and_joints():
    assert list(registered_kinds()) == ["truss", "plate"]
    assert [f.name for f in seed_forms()] == ["bay_truss", "truss", "plate"]
    assert kind_of("bay_truss") is element_kind("truss") and kind_of("plate") is element_kind("plate")
    assert joint_rule("truss", "truss").merges_nodes
    assert not joint_rule("plate", "plate").merges_nodes and not joint_rule("truss", "plate").merges_nodes
    assert joint_rule("plate", "truss") is None
    with pytest.raises(KeyError, match="unknown element kind 'beam'"):
        element_kind("beam")
