"""``let``: set a launch configuration (``name``, ``value``) in the current scope."""

from __future__ import annotations

from lss_launch.actions.action import Action, expose_action
from lss_launch.entity import ConditionAttributes, Entity


class LetAttributes(ConditionAttributes):
    name: str
    value: str


@expose_action("let")
class Let(Action):
    """``$(var NAME)`` is VALUE from here on (until the enclosing scoped group ends)."""

    Attributes = LetAttributes

    def __init__(self, entity: Entity, name, value):
        super().__init__(entity)
        self.name = name
        self.value = value

    @classmethod
    def parse(cls, e: Entity) -> Let:
        return cls(e, e.subst("name"), e.subst("value"))

    def execute(self, context, scope) -> None:
        scope.configs[context.evaluate(self.name, scope)] = context.evaluate(self.value, scope)
