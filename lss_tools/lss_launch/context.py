"""The state of one resolution: launch configurations per scope, the environment, what was found.

Actions execute against a :class:`LaunchContext` (like ros2/launch's ``LaunchContext``): they
evaluate substitutions through it, add the processes they describe to it and visit child actions
with it; a :class:`Scope` is the launch configurations and the current file of a group or include.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from lss_launch import executables
from lss_launch import substitutions as subs
from lss_launch.entity import SubstText
from lss_launch.errors import LaunchFileError
from lss_launch.executables import LookupFailed
from lss_launch.parser import LaunchFile, load
from lss_launch.substitutions import SubstitutionError
from lss_launch.supervisor import ProcessDescription


@dataclass
class Scope:
    """Launch configurations (``$(var)``) and the current launch file (``$(dirname)``)."""

    configs: dict
    file: str

    def child(self, configs: dict) -> Scope:
        """A scope with its own configurations (a scoped group)."""
        return Scope(configs, self.file)

    def in_file(self, file: str) -> Scope:
        """The same configurations with another current file (an include)."""
        return Scope(self.configs, file)


class LaunchContext:
    """Collects the processes of a launch; caches included files; guards against include cycles."""

    MAX_INCLUDE_DEPTH = 32

    def __init__(self, environ=None):
        self.environ = dict(os.environ if environ is None else environ)
        self.processes: list[ProcessDescription] = []
        self.declared: set[str] = set()  # names of every arg visited
        self.depth = 0
        self._cache: dict[str, LaunchFile] = {}

    def evaluate(self, s: SubstText, scope: Scope) -> str:
        """The value of a parsed string attribute in ``scope``."""
        ctx = subs.Context(scope.configs, self.environ, scope.file, executables.find_package_share)
        try:
            return subs.evaluate(s.parts, ctx)
        except (SubstitutionError, LookupFailed) as exc:
            raise LaunchFileError(s.file, s.field, s.raw, str(exc)) from None

    def load(self, path: str) -> LaunchFile:
        """An included file, parsed once per resolution."""
        if path not in self._cache:
            self._cache[path] = load(path)
        return self._cache[path]

    def visit(self, actions, scope: Scope) -> None:
        for action in actions:
            action.visit(self, scope)

    def timeout(self, scope: Scope, name: str, default: float, where) -> float:
        """A shutdown timeout from the launch configuration ``name`` (seconds >= 0)."""
        raw = scope.configs.get(name)
        if raw is None:
            return default
        try:
            value = float(raw)
        except ValueError:
            value = -1.0
        if not math.isfinite(value) or value < 0:
            raise LaunchFileError(
                where.file, f"{where.field} (launch argument {name})", raw, "must be a number of seconds >= 0"
            )
        return value
