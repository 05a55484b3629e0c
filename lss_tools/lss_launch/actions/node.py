"""``node``: a ROS node, started with the command line launch_ros builds.

EXE [args...] [--ros-args ros_args...] --ros-args [-r __node:=NAME] [-r __ns:=/NS]
    [--params-file FILE | -p NAME:=YAML]... [-r FROM:=TO]...
"""

from __future__ import annotations

import os

from lss_launch import executables
from lss_launch.actions.action import expose_action
from lss_launch.actions.params import ParamAttributes, parameter_arguments, parse_param
from lss_launch.actions.process import ProcessAction, ProcessAttributes
from lss_launch.entity import Attributes, Entity, split_command_line
from lss_launch.errors import LaunchFileError
from lss_launch.executables import LookupFailed
from lss_launch.names import NODE_NAME, namespace_problem, prefix_namespace


class RemapAttributes(Attributes):
    from_: str
    to: str


class NodeAttributes(ProcessAttributes):
    pkg: str = None
    exec: str
    name: str = None
    namespace: str = None
    exec_name: str = None
    args: str = None
    ros_args: str = None
    param: list[ParamAttributes] = None
    remap: list[RemapAttributes] = None


@expose_action("node")
class Node(ProcessAction):
    """EXEC of package PKG (or a command, without ``pkg``) with its name, namespace, parameters and remaps."""

    Attributes = NodeAttributes

    def __init__(self, entity: Entity):
        super().__init__(entity)
        self.pkg = entity.subst("pkg")
        self.exec = entity.subst("exec")
        self.name = entity.subst("name")
        self.namespace = entity.subst("namespace")
        self.exec_name = entity.subst("exec_name")
        args = entity.subst("args")
        self.args = split_command_line(args) if args is not None else []
        ros_args = entity.subst("ros_args")
        self.ros_args = split_command_line(ros_args) if ros_args is not None else []
        self.params = [parse_param(p) for p in entity.children("param")]
        self.remaps = [(r.subst("from"), r.subst("to")) for r in entity.children("remap")]

    @classmethod
    def parse(cls, e: Entity) -> Node:
        return cls(e)

    def execute(self, context, scope) -> None:
        desc = self.describe(context, scope)
        ev = lambda s: context.evaluate(s, scope)
        exe = ev(self.exec)
        if self.pkg is not None:
            pkg = ev(self.pkg)
            try:
                cmd = executables.find_executable(pkg, exe)
            except LookupFailed as exc:
                raise LaunchFileError(self.file, f"{self.field}.exec", exe, str(exc)) from None
            desc.package = pkg
        else:
            cmd = [self.check_command(context, exe, desc.cwd, "exec")]
        desc.executable = exe
        desc.label = ev(self.exec_name) if self.exec_name is not None else os.path.basename(exe)
        cmd += [ev(x) for x in self.args]
        if self.ros_args:
            cmd += ["--ros-args"] + [ev(x) for x in self.ros_args]
        cmd.append("--ros-args")
        if self.name is not None:
            name = ev(self.name)
            if not NODE_NAME.fullmatch(name):
                raise LaunchFileError(
                    self.file,
                    f"{self.field}.name",
                    name,
                    "a node name is letters, digits and '_', not starting with a digit",
                )
            desc.node_name = name
            cmd += ["-r", f"__node:={name}"]
        ns_value = ev(self.namespace) if self.namespace is not None else None
        ns = prefix_namespace(scope.configs.get("ros_namespace"), ns_value)
        if ns is not None:
            problem = namespace_problem(ns)
            if problem:
                raise LaunchFileError(
                    self.file,
                    f"{self.field}.namespace",
                    ns_value if ns_value is not None else ns,
                    f"namespace {ns!r} {problem}",
                )
            desc.namespace = ns
            cmd += ["-r", f"__ns:={ns}"]
        cmd += parameter_arguments(self.params, context, scope, desc.cwd)
        for src, dst in self.remaps:
            cmd += ["-r", f"{ev(src)}:={ev(dst)}"]
        desc.cmd = cmd
        context.processes.append(desc)
