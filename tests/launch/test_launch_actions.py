"""The action registry and the attribute models: one class per action, errors at the nested field."""

from __future__ import annotations

import pytest

from lss_launch import launch_file
from lss_launch.actions import REGISTRY
from lss_launch.actions.action import Action, expose_action
from lss_launch.entity import ConditionAttributes, Entity
from lss_launch.errors import LaunchFileError


def test_every_supported_action_is_a_registered_class_with_an_attribute_model():
    assert launch_file.SUPPORTED_ACTIONS == (
        "arg",
        "let",
        "node",
        "executable",
        "include",
        "group",
        "push-ros-namespace",
    )
    for name, cls in REGISTRY.items():
        assert issubclass(cls, Action) and cls.kind == name
        assert issubclass(cls.Attributes, ConditionAttributes), name
        assert cls.Attributes.model_config["extra"] == "forbid"


def test_an_action_registered_in_one_place_is_parsed_and_executed(world):
    @expose_action("lss-test-set")
    class SetTwice(Action):
        """A test action: sets launch configuration NAME to VALUE twice over."""

        class Attributes(ConditionAttributes):
            name: str
            value: str

        def __init__(self, entity: Entity):
            super().__init__(entity)
            self.name, self.value = entity.subst("name"), entity.subst("value")

        @classmethod
        def parse(cls, e):
            return cls(e)

        def execute(self, context, scope):
            scope.configs[context.evaluate(self.name, scope)] = context.evaluate(self.value, scope) * 2

    try:
        path = world.write(
            "t.launch.yaml",
            """\
            launch:
            - lss-test-set: {name: v, value: ab}
            - lss-test-set: {name: w, value: x, if: 'false'}
            - node: {pkg: fakepkg, exec: fake_node, args: "$(var v) $(var w none)"}
            """,
        )
        (p,) = launch_file.resolve(path, {}).processes
        assert p.cmd[1:3] == ["abab", "none"]
        bad = world.write("bad.launch.yaml", "launch:\n- lss-test-set: {name: v, valu: x}\n")
        with pytest.raises(LaunchFileError) as exc:
            launch_file.load(bad)
        assert exc.value.field == "launch[0].lss-test-set.value"
        assert "required attribute of lss-test-set" in exc.value.reason
    finally:
        del REGISTRY["lss-test-set"]
    with pytest.raises(RuntimeError, match="registered twice"):
        expose_action("node")(SetTwice)


@pytest.mark.parametrize(
    "body, field, value, reason",
    [
        (
            "- node: {pkg: fakepkg, exec: fake_node, param: [{name: a, param: [{name: b, typo: 1}]}]}",
            "launch[0].node.param[0].param[0].typo",
            1,
            "unknown attribute of param (allowed: name, value, param, from)",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, param: [{from: x.yaml, value: 1}]}",
            "launch[0].node.param[0].value",
            1,
            "a param with from takes no other attribute",
        ),
        (
            "- node: {pkg: fakepkg, exec: fake_node, remap: [1]}",
            "launch[0].node.remap",
            [1],
            "non-empty list of mappings",
        ),
        ("- node: {pkg: fakepkg, exec: fake_node, env: []}", "launch[0].node.env", [], "non-empty list of mappings"),
        ("- node: {pkg: fakepkg, exec: fake_node, respawn: 3}", "launch[0].node.respawn", 3, "must be true or false"),
        ("- group: {keep: [{name: k, value: 1}]}", "launch[0].group.keep[0].value", 1, "(quote it: '1')"),
        ("- include: {file: f, arg: [{name: a}]}", "launch[0].include.arg[0].value", None, "required attribute of arg"),
        ("- let: {name: a, value: b, unless: 0}", "launch[0].let.unless", 0, "must be a string"),
        ("- executable: {cmd: ls, name: [x]}", "launch[0].executable.name", ["x"], "must be a string, got a list"),
    ],
)
def test_attribute_errors_name_the_nested_field(world, body, field, value, reason):
    path = world.write("bad.launch.yaml", "launch:\n" + body + "\n")
    with pytest.raises(LaunchFileError) as exc:
        launch_file.load(path)
    assert (exc.value.source, exc.value.field, exc.value.value) == (str(path), field, value)
    assert reason in exc.value.reason, exc.value.reason
