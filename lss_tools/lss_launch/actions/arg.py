"""``arg``: declare a launch argument (``name``, ``default``, ``description``, ``choice``)."""

from __future__ import annotations

import re
from dataclasses import dataclass

from lss_launch import substitutions as subs
from lss_launch.actions.action import Action, expose_action
from lss_launch.entity import Attributes, ConditionAttributes, Entity
from lss_launch.errors import LaunchFileError


@dataclass
class ArgInfo:
    """A declared launch argument, for ``--show-args``."""

    name: str
    default: str | None
    description: str | None
    choices: list[str] | None
    conditional: bool
    file: str


class ChoiceAttributes(Attributes):
    value: str


class ArgAttributes(ConditionAttributes):
    name: str
    default: str = None
    description: str = None
    choice: list[ChoiceAttributes] = None


@expose_action("arg")
class Arg(Action):
    """Sets launch configuration NAME from the command line, else from ``default`` (or fails)."""

    Attributes = ArgAttributes

    def __init__(self, entity: Entity, name, default, description, choices):
        super().__init__(entity)
        self.name = name
        self.default = default
        self.description = description
        self.choices = choices

    @classmethod
    def parse(cls, e: Entity) -> Arg:
        name = e.literal("name")
        if not re.fullmatch(r"[^\s:=$()]+", name):
            raise e.error("name", name, "an argument name has no spaces, ':', '=', '$' or parentheses")
        choices = None
        if e.has("choice"):
            choices = [c.literal("value") for c in e.children("choice")]
        default = e.subst("default")
        if (
            choices is not None
            and default is not None
            and not subs.has_substitutions(default.parts)
            and default.raw not in choices
        ):
            raise e.error("default", default.raw, f"not one of the choices {choices}")
        return cls(e, name, default, e.literal("description"), choices)

    def arguments(self, conditional: bool) -> list[ArgInfo]:
        default = self.default.raw if self.default else None
        return [ArgInfo(self.name, default, self.description, self.choices, conditional, self.file)]

    def execute(self, context, scope) -> None:
        context.declared.add(self.name)
        if self.name not in scope.configs:
            if self.default is None:
                raise LaunchFileError(
                    self.file,
                    f"{self.field}.name",
                    self.name,
                    f"required launch argument not provided (pass {self.name}:=VALUE)",
                )
            scope.configs[self.name] = context.evaluate(self.default, scope)
        if self.choices is not None and scope.configs[self.name] not in self.choices:
            raise LaunchFileError(
                self.file,
                f"{self.field}.name",
                scope.configs[self.name],
                f"launch argument {self.name!r} must be one of {self.choices}",
            )
