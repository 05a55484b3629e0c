"""``executable``: any command (``cmd``, ``name`` and the process attributes)."""

from __future__ import annotations

import os

from lss_launch.actions.action import expose_action
from lss_launch.actions.process import ProcessAction, ProcessAttributes
from lss_launch.entity import Entity, split_command_line


class ExecutableAttributes(ProcessAttributes):
    cmd: str
    name: str = None


@expose_action("executable")
class Executable(ProcessAction):
    """``cmd`` split into arguments like a shell (a substitution's value stays one argument)."""

    Attributes = ExecutableAttributes

    def __init__(self, entity: Entity):
        super().__init__(entity)
        cmd = entity.subst("cmd")
        self.cmd = split_command_line(cmd)
        if not self.cmd:
            raise entity.error("cmd", cmd.raw, "empty command")
        self.name = entity.subst("name")

    @classmethod
    def parse(cls, e: Entity) -> Executable:
        return cls(e)

    def execute(self, context, scope) -> None:
        desc = self.describe(context, scope)
        cmd = [context.evaluate(x, scope) for x in self.cmd]
        desc.cmd = [self.check_command(context, cmd[0], desc.cwd, "cmd"), *cmd[1:]]
        desc.label = context.evaluate(self.name, scope) if self.name is not None else os.path.basename(cmd[0])
        context.processes.append(desc)
