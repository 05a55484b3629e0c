"""``group``: child actions with their own scope (``scoped``, ``forwarding``, ``keep``, ``children``)."""

from __future__ import annotations

from typing import Any

from lss_launch import substitutions as subs
from lss_launch.actions.action import Action, expose_action, parse_actions
from lss_launch.entity import ConditionAttributes, Entity, NameValueAttributes, SubstText, name_value_list, to_bool


class GroupAttributes(ConditionAttributes):
    scoped: bool | str = None
    forwarding: bool | str = None
    keep: list[NameValueAttributes] = None
    children: Any = None


@expose_action("group")
class Group(Action):
    """Runs its children; a scoped group (the default) restores the launch configurations afterwards,
    a non-forwarding one starts its children with only ``keep``."""

    Attributes = GroupAttributes

    def __init__(self, entity: Entity, scoped: bool, forwarding: bool, keep, children):
        super().__init__(entity)
        self.scoped = scoped
        self.forwarding = forwarding
        self.keep = keep
        self.children = children

    @classmethod
    def prepare(cls, data):
        # launch_yaml's shorthand: "- group: [actions]" is a group with those children.
        return {"children": data} if isinstance(data, list) else super().prepare(data)

    @classmethod
    def parse(cls, e: Entity) -> Group:
        flags = []
        for key in ("scoped", "forwarding"):
            v = e.boolean(key)
            if isinstance(v, SubstText):
                if subs.has_substitutions(v.parts):
                    raise e.error(key, v.raw, "must be true or false (substitutions are not supported here)")
                v = to_bool(v.raw, v)
            flags.append(True if v is None else v)
        keep = name_value_list(e, "keep")
        children = e.value("children")
        if children is None:
            children = []
        if not isinstance(children, list):
            raise e.error("children", children, "must be a list of actions")
        return cls(e, *flags, keep, parse_actions(children, e.file, f"{e.field}.children"))

    def arguments(self, conditional: bool):
        return [info for a in self.children for info in a.arguments(conditional or a.condition is not None)]

    def execute(self, context, scope) -> None:
        keep = {}
        for n, v in self.keep:
            keep[context.evaluate(n, scope)] = context.evaluate(v, scope)
        if not self.scoped:
            scope.configs.update(keep)
            context.visit(self.children, scope)
            return
        configs = dict(scope.configs) if self.forwarding else {}
        configs.update(keep)
        context.visit(self.children, scope.child(configs))
