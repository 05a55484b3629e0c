"""What ``node`` and ``executable`` share: process attributes and the process description."""

from __future__ import annotations

import os
import shutil

from lss_launch.actions.action import Action
from lss_launch.entity import ConditionAttributes, Entity, NameValueAttributes, SubstText, name_value_list, to_bool
from lss_launch.errors import LaunchFileError
from lss_launch.supervisor import DEFAULT_SIGKILL_TIMEOUT, DEFAULT_SIGTERM_TIMEOUT, ProcessDescription

OUTPUT_VALUES = ("screen", "log", "both", "own_log", "full")


class ProcessAttributes(ConditionAttributes):
    cwd: str = None
    env: list[NameValueAttributes] = None
    output: str = None
    respawn: bool | str = None
    respawn_delay: float = None
    on_exit: str = None


class ProcessAction(Action):
    """A process to start: its environment, working directory, output and respawn/exit policy."""

    Attributes = ProcessAttributes

    def __init__(self, entity: Entity):
        super().__init__(entity)
        self.cwd: SubstText | None = entity.subst("cwd")
        self.env = name_value_list(entity, "env")
        output = entity.literal("output")
        if output is not None and output not in OUTPUT_VALUES:
            raise entity.error("output", output, f"must be one of {', '.join(OUTPUT_VALUES)}")
        self.output = output or "log"
        respawn = entity.boolean("respawn")
        self.respawn: bool | SubstText = False if respawn is None else respawn
        self.respawn_delay = entity.duration("respawn_delay")
        on_exit = entity.literal("on_exit")
        if on_exit is not None and on_exit != "shutdown":
            raise entity.error("on_exit", on_exit, "the only supported value is 'shutdown' (as in ros2 launch)")
        self.on_exit_shutdown = on_exit is not None

    def describe(self, context, scope) -> ProcessDescription:
        """The process description without its command line and label (the subclass adds them)."""
        env = {}
        for n, v in self.env:
            env[context.evaluate(n, scope)] = context.evaluate(v, scope)
        cwd = context.evaluate(self.cwd, scope) if self.cwd is not None else None
        if cwd is not None and not os.path.isdir(cwd):
            raise LaunchFileError(self.file, f"{self.field}.cwd", cwd, "no such directory")
        respawn = self.respawn
        if not isinstance(respawn, bool):
            respawn = to_bool(context.evaluate(respawn, scope), respawn)
        return ProcessDescription(
            label="",
            cmd=[],
            env=env,
            cwd=cwd,
            respawn=respawn,
            respawn_delay=self.respawn_delay or 0.0,
            on_exit_shutdown=self.on_exit_shutdown,
            sigterm_timeout=context.timeout(scope, "sigterm_timeout", DEFAULT_SIGTERM_TIMEOUT, self),
            sigkill_timeout=context.timeout(scope, "sigkill_timeout", DEFAULT_SIGKILL_TIMEOUT, self),
            output=self.output,
            origin=f"{self.file}: {self.field}",
            kind=self.kind,
        )

    def check_command(self, context, exe: str, cwd: str | None, key: str) -> str:
        """``exe`` if it names an executable file (a path, or a command on the launch's PATH)."""
        if "/" in exe:
            full = exe if os.path.isabs(exe) else os.path.join(cwd or os.getcwd(), exe)
            ok = os.path.isfile(full) and os.access(full, os.X_OK)
        else:
            ok = shutil.which(exe, path=context.environ.get("PATH", os.defpath)) is not None
        if not ok:
            raise LaunchFileError(
                self.file, f"{self.field}.{key}", exe, "executable not found" + ("" if "/" in exe else " on PATH")
            )
        return exe
