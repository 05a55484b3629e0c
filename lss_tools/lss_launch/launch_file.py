"""ROS 2 YAML launch files (the ``launch_yaml`` frontend of ``ros2 launch``): parse, validate, resolve.

:func:`load` reads a file and checks its structure (every action, attribute and
substitution, also in branches whose condition will be false); :func:`resolve` then walks
it like ``ros2 launch`` visits a launch description (arguments, ``let``, conditions,
groups, includes, pushed namespaces) and returns the processes to start, as
:class:`~lss_launch.supervisor.ProcessDescription` with the command line launch_ros
would build (see :mod:`lss_launch.actions.node`).

This module is the entry point; the work is done by:

* :mod:`.parser`: the YAML file and its ``launch:`` list;
* :mod:`.entity`: an action's attributes, validated against its ``Attributes`` model;
* :mod:`.actions`: one module per action, each registered with ``@expose_action``;
* :mod:`.context`: the state of a resolution (scopes, processes, includes);
* :mod:`.substitutions`: ``$(...)`` parsing and evaluation.

Every error is a :class:`LaunchFileError` (an :class:`~lss_core.errors.InputError`) naming the
file, the field (e.g. ``launch[2].node.param[0].value``) and the value. What is supported is listed
in README.md ("Launch files"); anything else is rejected rather than ignored.
"""

from __future__ import annotations

from dataclasses import dataclass

from lss_launch.actions import REGISTRY, ArgInfo
from lss_launch.actions.params import encode_parameter_value
from lss_launch.context import LaunchContext, Scope
from lss_launch.errors import LaunchFileError
from lss_launch.names import namespace_problem, prefix_namespace
from lss_launch.parser import LaunchFile, load
from lss_launch.supervisor import ProcessDescription

#: the actions lss launch implements, by their YAML name
SUPPORTED_ACTIONS = tuple(REGISTRY)


@dataclass
class Resolution:
    """What a launch file gives for given arguments."""

    processes: list[ProcessDescription]
    declared: set  # names of every arg visited
    launch_file: LaunchFile


def resolve(launch, cli_args: dict | None = None, environ=None) -> Resolution:
    """Visit a launch file (a path or a :class:`LaunchFile`) with ``name:=value`` arguments."""
    lf = launch if isinstance(launch, LaunchFile) else load(launch)
    context = LaunchContext(environ)
    context.visit(lf.actions, Scope(dict(cli_args or {}), lf.path))
    return Resolution(context.processes, context.declared, lf)


def parse_cli_arguments(items) -> dict:
    """``['a:=1', 'b:=x y']`` -> ``{'a': '1', 'b': 'x y'}``."""
    out = {}
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            raise LaunchFileError("command line", "arguments", item, "expected NAME:=VALUE")
        out[name] = value
    return out


__all__ = [
    "SUPPORTED_ACTIONS",
    "ArgInfo",
    "LaunchFile",
    "LaunchFileError",
    "Resolution",
    "encode_parameter_value",
    "load",
    "namespace_problem",
    "parse_cli_arguments",
    "prefix_namespace",
    "resolve",
]
