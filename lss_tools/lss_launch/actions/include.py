"""``include``: run another YAML launch file (``file``, ``arg``) in the current scope."""

from __future__ import annotations

import os

from lss_launch.actions.action import Action, expose_action
from lss_launch.entity import ConditionAttributes, Entity, NameValueAttributes, name_value_list
from lss_launch.errors import LaunchFileError


class IncludeAttributes(ConditionAttributes):
    file: str
    arg: list[NameValueAttributes] = None


@expose_action("include")
class Include(Action):
    """The included file's actions, with the include's ``arg`` values set first."""

    Attributes = IncludeAttributes

    def __init__(self, entity: Entity, file_attr, args):
        super().__init__(entity)
        self.file_attr = file_attr
        self.args = args

    @classmethod
    def parse(cls, e: Entity) -> Include:
        return cls(e, e.subst("file"), name_value_list(e, "arg"))

    def execute(self, context, scope) -> None:
        path = context.evaluate(self.file_attr, scope)
        full = os.path.abspath(path)  # like ros2 launch: a relative path is relative to the working directory
        if not os.path.isfile(full):
            raise LaunchFileError(
                self.file,
                f"{self.field}.file",
                path,
                f"included launch file not found ({full}); "
                "a relative path is relative to the working directory: use $(dirname)/...",
            )
        if context.depth >= context.MAX_INCLUDE_DEPTH:
            raise LaunchFileError(
                self.file, f"{self.field}.file", path, "includes nested too deeply (an include cycle?)"
            )
        included = context.load(full)
        # As in ros2 launch, the include's arguments are evaluated once the included file is the current
        # one ($(dirname) in an arg value is the included file's directory), and they are set in the
        # current launch configurations: they stay set after the include (includes are not scoped).
        inner = scope.in_file(full)
        names = [context.evaluate(n, inner) for n, _ in self.args]
        for info in included.arguments():
            if not info.conditional and info.default is None and info.name not in names:
                raise LaunchFileError(
                    self.file,
                    f"{self.field}.arg",
                    names,
                    f"the included file {full} requires argument {info.name!r}: add "
                    f"{{name: {info.name}, value: ...}} to the include's arg list",
                )
        for n, v in self.args:
            inner.configs[context.evaluate(n, inner)] = context.evaluate(v, inner)
        context.depth += 1
        try:
            context.visit(included.actions, inner)
        finally:
            context.depth -= 1
