"""ROS 2 YAML launch files (the ``launch_yaml`` frontend of ``ros2 launch``): parse, validate, resolve.

:func:`load` reads a file and checks its structure (every action, attribute and
substitution, also in branches whose condition will be false); :func:`resolve` then walks
it like ``ros2 launch`` visits a launch description (arguments, ``let``, conditions,
groups, includes, pushed namespaces) and returns the processes to start, as
:class:`~lss_launch.supervisor.ProcessDescription` with the command line launch_ros
would build::

    EXE [args...] [--ros-args ros_args...] --ros-args [-r __node:=NAME] [-r __ns:=/NS]
        [--params-file FILE | -p NAME:=YAML]... [-r FROM:=TO]...

Every error is an :class:`~lss_core.errors.InputError` naming the file, the
field (e.g. ``launch[2].node.param[0].value``) and the value. What is supported is listed
in README.md ("Launch files"); anything else is rejected rather than ignored.
"""

from __future__ import annotations

import math
import os
import re
import shutil
from dataclasses import dataclass, field

import yaml

from lss_core.errors import InputError
from lss_launch import executables
from lss_launch import substitutions as subs
from lss_launch.executables import LookupFailed
from lss_launch.substitutions import SubstitutionError
from lss_launch.supervisor import DEFAULT_SIGKILL_TIMEOUT, DEFAULT_SIGTERM_TIMEOUT, ProcessDescription


class LaunchFileError(InputError):
    """A launch file (or a launch argument) that cannot be used."""


# ----------------------------------------------------------------------------- YAML loading


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader (what launch_yaml uses), but a repeated key is an error."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=True)
        if key in seen and key != "<<":
            raise yaml.constructor.ConstructorError(None, None, f"duplicate key {key!r}", key_node.start_mark)
        seen.add(key)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_Loader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


# ----------------------------------------------------------------------------- parsed actions


@dataclass(frozen=True)
class _S:
    """A string attribute with its parsed substitutions and where it came from."""

    parts: subs.Parts
    raw: str
    file: str
    field: str


@dataclass
class _Action:
    file: str
    field: str
    condition: tuple | None = None  # ("if" | "unless", _S)


@dataclass
class ArgAction(_Action):
    name: str = ""
    default: _S | None = None
    description: str | None = None
    choices: list[str] | None = None


@dataclass
class LetAction(_Action):
    name: _S | None = None
    value: _S | None = None


@dataclass
class PushNamespaceAction(_Action):
    namespace: _S | None = None


@dataclass
class GroupAction(_Action):
    scoped: bool = True
    forwarding: bool = True
    keep: list = field(default_factory=list)  # [(_S name, _S value)]
    children: list = field(default_factory=list)


@dataclass
class IncludeAction(_Action):
    file_attr: _S | None = None
    args: list = field(default_factory=list)  # [(_S name, _S value)]


@dataclass
class _ParamFile:
    path: _S


@dataclass
class _ParamValue:
    name: _S
    value: object = None  # scalar | _S | list of those | list[_ParamValue] (nested)
    nested: bool = False
    file: str = ""
    field: str = ""


@dataclass
class ProcessAction(_Action):
    """``node`` or ``executable``."""

    kind: str = "node"
    pkg: _S | None = None
    exec: _S | None = None
    cmd: list | None = None  # executable: [[parts of one argument], ...]
    name: _S | None = None
    namespace: _S | None = None
    exec_name: _S | None = None
    args: list | None = None
    ros_args: list | None = None
    params: list = field(default_factory=list)
    remaps: list = field(default_factory=list)  # [(_S, _S)]
    env: list = field(default_factory=list)  # [(_S, _S)]
    cwd: _S | None = None
    output: str = "log"
    respawn: object = False  # bool | _S
    respawn_delay: float | None = None
    on_exit_shutdown: bool = False


@dataclass
class ArgInfo:
    """A declared launch argument, for ``--show-args``."""

    name: str
    default: str | None
    description: str | None
    choices: list[str] | None
    conditional: bool
    file: str


@dataclass
class LaunchFile:
    path: str
    actions: list

    def arguments(self) -> list[ArgInfo]:
        """The ``arg`` actions of this file (also inside groups; not those of included files)."""
        out: list[ArgInfo] = []

        def walk(actions, conditional):
            for a in actions:
                c = conditional or a.condition is not None
                if isinstance(a, ArgAction):
                    out.append(
                        ArgInfo(a.name, a.default.raw if a.default else None, a.description, a.choices, c, a.file)
                    )
                elif isinstance(a, GroupAction):
                    walk(a.children, c)

        walk(self.actions, False)
        return out


# ----------------------------------------------------------------------------- entity checking

SUPPORTED_ACTIONS = ("arg", "let", "node", "executable", "include", "group", "push-ros-namespace")
#: ros2 launch actions that lss launch does not implement (rejected with a dedicated message).
KNOWN_UNSUPPORTED_ACTIONS = (
    "set_env",
    "set-env",
    "unset_env",
    "unset-env",
    "append_env",
    "prepend_env",
    "timer",
    "log",
    "shutdown",
    "set_parameter",
    "set_parameters_from_file",
    "set_remap",
    "set_use_sim_time",
    "set_ros_log_dir",
    "push_ros_namespace",
    "node_container",
    "composable_node_container",
    "load_composable_node",
    "composable_node",
    "lifecycle_node",
    "for",
    "for_each",
    "reset",
    "register_event_handler",
    "set_launch_configuration",
)
_ALLOWED = {
    "arg": ("name", "default", "description", "choice", "if", "unless"),
    "let": ("name", "value", "if", "unless"),
    "push-ros-namespace": ("namespace", "if", "unless"),
    "group": ("scoped", "forwarding", "keep", "children", "if", "unless"),
    "include": ("file", "arg", "if", "unless"),
    "node": (
        "pkg",
        "exec",
        "name",
        "namespace",
        "exec_name",
        "args",
        "ros_args",
        "param",
        "remap",
        "env",
        "cwd",
        "output",
        "respawn",
        "respawn_delay",
        "on_exit",
        "if",
        "unless",
    ),
    "executable": ("cmd", "name", "cwd", "env", "output", "respawn", "respawn_delay", "on_exit", "if", "unless"),
}
#: attributes ros2 launch knows (for some versions) but lss launch does not implement -> hint
_KNOWN_UNSUPPORTED_ATTRS = {
    "launch-prefix": "",
    "shell": "",
    "emulate_tty": "",
    "node-name": " (use name)",
    "log_cmd": "",
    "allow_substs": "",
    "type": " (the value's YAML type is used)",
    "sigterm_timeout": " (set the launch configuration instead: sigterm_timeout:=S, or a let in a group)",
    "sigkill_timeout": " (set the launch configuration instead: sigkill_timeout:=S, or a let in a group)",
    "respawn_max_retries": "",
}
OUTPUT_VALUES = ("screen", "log", "both", "own_log", "full")


def _type_name(value) -> str:
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a float",
        list: "a list",
        dict: "a mapping",
        type(None): "empty",
    }.get(type(value), type(value).__name__)


class _Entity:
    """The attributes of one action; tracks which were read so that leftovers are errors."""

    def __init__(self, data, file: str, field: str, kind: str):
        self.data = data
        self.file = file
        self.field = field
        self.kind = kind
        self.read = set()

    def error(self, key, value, reason) -> LaunchFileError:
        return LaunchFileError(self.file, f"{self.field}.{key}" if key else self.field, value, reason)

    def has(self, key) -> bool:
        return isinstance(self.data, dict) and key in self.data

    def raw(self, key, required=False):
        if not self.has(key):
            if required:
                raise self.error(key, None, f"required attribute of {self.kind}")
            return None
        self.read.add(key)
        return self.data[key]

    def text(self, key, required=False) -> str | None:
        value = self.raw(key, required)
        if value is None and not self.has(key):
            return None
        if not isinstance(value, str):
            hint = f" (quote it: '{value}')" if isinstance(value, (bool, int, float)) else ""
            raise self.error(
                key,
                value,
                f"must be a string, got {_type_name(value)}{hint}; "
                "ros2 launch's YAML frontend accepts only strings here",
            )
        return value

    def subst(self, key, required=False) -> _S | None:
        value = self.text(key, required)
        if value is None:
            return None
        return _parse_subst(value, self.file, f"{self.field}.{key}")

    def literal(self, key, required=False) -> str | None:
        """A string attribute that ros2 launch takes literally (no substitutions)."""
        value = self.text(key, required)
        if value is not None and "$(" in value:
            raise self.error(key, value, "substitutions are not allowed in this attribute")
        return value

    def boolean(self, key):
        """bool, or a string (with substitutions) that must give true/false: returns bool | _S | None."""
        value = self.raw(key)
        if value is None and not self.has(key):
            return None
        if isinstance(value, bool):
            return value
        if isinstance(value, str):
            s = _parse_subst(value, self.file, f"{self.field}.{key}")
            if not subs.has_substitutions(s.parts):
                _to_bool(value, s)
            return s
        raise self.error(key, value, f"must be true or false, got {_type_name(value)}")

    def float_number(self, key) -> float | None:
        value = self.raw(key)
        if value is None and not self.has(key):
            return None
        if isinstance(value, bool) or not isinstance(value, float):
            hint = f" (write {value}.0)" if isinstance(value, int) and not isinstance(value, bool) else ""
            raise self.error(
                key, value, f"must be a float{hint}; ros2 launch's YAML frontend rejects {_type_name(value)} here"
            )
        if not math.isfinite(value) or value < 0:
            raise self.error(key, value, "must be a finite number >= 0")
        return value

    def entities(self, key) -> list | None:
        """A list of mappings (``param``, ``remap``, ``arg``, ``env``, ``keep``, ``choice``)."""
        value = self.raw(key)
        if value is None and not self.has(key):
            return None
        if not isinstance(value, list) or not value or not all(isinstance(x, dict) for x in value):
            raise self.error(key, value, "must be a non-empty list of mappings, e.g. [{name: ..., value: ...}]")
        return [_Entity(x, self.file, f"{self.field}.{key}[{i}]", key) for i, x in enumerate(value)]

    def finish(self) -> None:
        if not isinstance(self.data, dict):
            return
        allowed = _ALLOWED.get(self.kind)
        for key in self.data:
            if key in self.read:
                continue
            if key in _KNOWN_UNSUPPORTED_ATTRS:
                reason = (
                    f"{key!r} is a ros2 launch attribute that lss launch does not support"
                    + _KNOWN_UNSUPPORTED_ATTRS[key]
                )
            else:
                reason = f"unknown attribute of {self.kind}"
            ok = allowed if allowed is not None else sorted(self.read)
            raise self.error(key, self.data[key], f"{reason} (allowed: {', '.join(ok)})")


def _parse_subst(value: str, file: str, field_: str) -> _S:
    try:
        return _S(subs.parse(value), value, file, field_)
    except SubstitutionError as exc:
        raise LaunchFileError(file, field_, value, str(exc)) from None


def _to_bool(text: str, s: _S) -> bool:
    """A condition or boolean value as ros2 launch reads it: true/false/1/0, any case."""
    v = text.lower()
    if v in ("true", "1"):
        return True
    if v in ("false", "0"):
        return False
    raise LaunchFileError(s.file, s.field, s.raw if text == s.raw else text, "must be true or false (or 1 or 0)")


def _parse_cmdline(s: _S) -> list:
    try:
        return [_S(parts, s.raw, s.file, s.field) for parts in subs.split_command_line(s.parts)]
    except SubstitutionError as exc:
        raise LaunchFileError(s.file, s.field, s.raw, str(exc)) from None


# ----------------------------------------------------------------------------- parsing


def load(path) -> LaunchFile:
    """Read and check a YAML launch file."""
    path = os.path.abspath(os.fspath(path))
    if path.endswith((".py", ".xml")):
        raise LaunchFileError(
            path,
            "file",
            os.path.basename(path),
            "only YAML launch files are supported by lss launch (not Python or XML)",
        )
    try:
        with open(path, encoding="utf-8") as f:
            tree = yaml.load(f, Loader=_Loader)
    except FileNotFoundError:
        raise LaunchFileError(path, "file", path, "no such launch file") from None
    except OSError as exc:
        raise LaunchFileError(path, "file", path, f"cannot be read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        raise LaunchFileError(path, "yaml", None, f"not valid YAML: {exc}") from None
    if not isinstance(tree, dict) or len(tree) != 1:
        raise LaunchFileError(
            path,
            "(root)",
            tree if not isinstance(tree, dict) else list(tree),
            "a launch file is a mapping with the single key 'launch'",
        )
    ((root, body),) = tree.items()
    if root != "launch":
        raise LaunchFileError(path, "(root)", root, "the root key must be 'launch'")
    if body is None:
        body = []
    if not isinstance(body, list):
        raise LaunchFileError(path, "launch", body, "must be a list of actions (- node: {...})")
    return LaunchFile(path, _parse_actions(body, path, "launch"))


def _parse_actions(items: list, file: str, field_: str) -> list:
    return [_parse_action(item, file, f"{field_}[{i}]") for i, item in enumerate(items)]


def _parse_action(item, file: str, field_: str):
    if not isinstance(item, dict) or len(item) != 1:
        raise LaunchFileError(file, field_, item, "an action is a mapping with one key, the action type (e.g. node:)")
    ((kind, data),) = item.items()
    where = f"{field_}.{kind}"
    if kind not in SUPPORTED_ACTIONS:
        if kind in KNOWN_UNSUPPORTED_ACTIONS:
            reason = f"{kind!r} is a ros2 launch action that lss launch does not support"
        else:
            reason = "unknown action"
        raise LaunchFileError(file, field_, kind, f"{reason} (supported: {', '.join(SUPPORTED_ACTIONS)})")
    if kind == "group" and isinstance(data, list):
        data = {"children": data}
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise LaunchFileError(file, where, data, f"the attributes of {kind} must be a mapping")
    e = _Entity(data, file, where, kind)
    cond = _condition(e)
    action = _PARSERS[kind](e, cond)
    e.finish()
    return action


def _condition(e: _Entity):
    c_if, c_unless = e.subst("if"), e.subst("unless")
    if c_if is not None and c_unless is not None:
        raise e.error("unless", c_unless.raw, "if and unless cannot be used together")
    if c_if is not None:
        return ("if", c_if)
    if c_unless is not None:
        return ("unless", c_unless)
    return None


def _p_arg(e, cond):
    name = e.literal("name", required=True)
    if not re.fullmatch(r"[^\s:=$()]+", name):
        raise e.error("name", name, "an argument name has no spaces, ':', '=', '$' or parentheses")
    choices = None
    ents = e.entities("choice")
    if ents is not None:
        choices = []
        for c in ents:
            choices.append(c.literal("value", required=True))
            c.finish()
    default = e.subst("default")
    if (
        choices is not None
        and default is not None
        and not subs.has_substitutions(default.parts)
        and default.raw not in choices
    ):
        raise e.error("default", default.raw, f"not one of the choices {choices}")
    return ArgAction(
        e.file, e.field, cond, name=name, default=default, description=e.literal("description"), choices=choices
    )


def _p_let(e, cond):
    return LetAction(e.file, e.field, cond, name=e.subst("name", required=True), value=e.subst("value", required=True))


def _p_push(e, cond):
    return PushNamespaceAction(e.file, e.field, cond, namespace=e.subst("namespace", required=True))


def _name_value_list(e: _Entity, key: str, value_key: str = "value") -> list:
    out = []
    for x in e.entities(key) or []:
        out.append((x.subst("name", required=True), x.subst(value_key, required=True)))
        x.finish()
    return out


def _p_group(e, cond):
    scoped, forwarding = e.boolean("scoped"), e.boolean("forwarding")
    for key, v in (("scoped", scoped), ("forwarding", forwarding)):
        if isinstance(v, _S) and subs.has_substitutions(v.parts):
            raise e.error(key, v.raw, "must be true or false (substitutions are not supported here)")
    scoped = True if scoped is None else (scoped if isinstance(scoped, bool) else _to_bool(scoped.raw, scoped))
    forwarding = (
        True
        if forwarding is None
        else (forwarding if isinstance(forwarding, bool) else _to_bool(forwarding.raw, forwarding))
    )
    keep = _name_value_list(e, "keep")
    children = e.raw("children")
    if children is None:
        children = []
    if not isinstance(children, list):
        raise e.error("children", children, "must be a list of actions")
    return GroupAction(
        e.file,
        e.field,
        cond,
        scoped=scoped,
        forwarding=forwarding,
        keep=keep,
        children=_parse_actions(children, e.file, f"{e.field}.children"),
    )


def _p_include(e, cond):
    return IncludeAction(
        e.file, e.field, cond, file_attr=e.subst("file", required=True), args=_name_value_list(e, "arg")
    )


def _p_process_common(e, a: ProcessAction):
    a.cwd = e.subst("cwd")
    a.env = _name_value_list(e, "env")
    output = e.literal("output")
    if output is not None:
        if output not in OUTPUT_VALUES:
            raise e.error("output", output, f"must be one of {', '.join(OUTPUT_VALUES)}")
        a.output = output
    respawn = e.boolean("respawn")
    if respawn is not None:
        a.respawn = respawn
    a.respawn_delay = e.float_number("respawn_delay")
    on_exit = e.literal("on_exit")
    if on_exit is not None:
        if on_exit != "shutdown":
            raise e.error("on_exit", on_exit, "the only supported value is 'shutdown' (as in ros2 launch)")
        a.on_exit_shutdown = True


def _p_node(e, cond):
    a = ProcessAction(e.file, e.field, cond, kind="node")
    a.pkg = e.subst("pkg")
    a.exec = e.subst("exec", required=True)
    a.name = e.subst("name")
    a.namespace = e.subst("namespace")
    a.exec_name = e.subst("exec_name")
    args = e.subst("args")
    a.args = _parse_cmdline(args) if args is not None else None
    ros_args = e.subst("ros_args")
    a.ros_args = _parse_cmdline(ros_args) if ros_args is not None else None
    a.params = [_parse_param(p) for p in e.entities("param") or []]
    for r in e.entities("remap") or []:
        a.remaps.append((r.subst("from", required=True), r.subst("to", required=True)))
        r.finish()
    _p_process_common(e, a)
    return a


def _p_executable(e, cond):
    a = ProcessAction(e.file, e.field, cond, kind="executable")
    cmd = e.subst("cmd", required=True)
    a.cmd = _parse_cmdline(cmd)
    if not a.cmd:
        raise e.error("cmd", cmd.raw, "empty command")
    a.name = e.subst("name")
    _p_process_common(e, a)
    return a


def _parse_param(p: _Entity):
    if p.has("from"):
        if p.has("name"):
            raise p.error("name", p.data["name"], "name and from cannot be used together")
        path = p.subst("from", required=True)
        p.finish()
        return _ParamFile(path)
    if not p.has("name"):
        raise p.error("", p.data, "a param needs either name (with value or nested param) or from")
    name = p.subst("name", required=True)
    if p.has("value") and p.has("param"):
        raise p.error("param", p.data["param"], "value and nested param cannot be used together")
    if p.has("param"):
        nested = [_parse_param(x) for x in p.entities("param")]
        if any(isinstance(x, _ParamFile) for x in nested):
            raise p.error("param", p.data["param"], "a nested param cannot use from")
        p.finish()
        return _ParamValue(name, nested, True, p.file, p.field)
    if not p.has("value"):
        raise p.error("value", None, "a param needs a value (or nested param)")
    raw = p.raw("value")
    fld = f"{p.field}.value"

    def item(v, where):
        if isinstance(v, (bool, int, float)):
            return v
        if isinstance(v, str):
            s = _parse_subst(v, p.file, where)
            return s if subs.has_substitutions(s.parts) else v
        raise LaunchFileError(
            p.file,
            where,
            v,
            f"a parameter value must be a string, number, boolean or a list of them, got {_type_name(v)}",
        )

    if isinstance(raw, list):
        if not raw:
            raise p.error("value", raw, "an empty list has no parameter type")
        value = [item(v, f"{fld}[{i}]") for i, v in enumerate(raw)]
        if _uniform([v for v in value if not isinstance(v, _S)]) is None:
            raise p.error("value", raw, "a list parameter must hold items of one type")
    else:
        value = item(raw, fld)
    p.finish()
    return _ParamValue(name, value, False, p.file, p.field)


def _scalar_kind(v) -> str:
    return (
        "bool" if isinstance(v, bool) else "int" if isinstance(v, int) else "float" if isinstance(v, float) else "str"
    )


def _uniform(values: list):
    """``values`` as a list of one scalar type (ints and floats give floats), or None if they are not."""
    if not all(isinstance(v, (bool, int, float, str)) for v in values):
        return None
    kinds = {_scalar_kind(v) for v in values}
    if kinds == {"int", "float"}:
        return [float(v) for v in values]
    return list(values) if len(kinds) <= 1 else None


_PARSERS = {
    "arg": _p_arg,
    "let": _p_let,
    "push-ros-namespace": _p_push,
    "group": _p_group,
    "include": _p_include,
    "node": _p_node,
    "executable": _p_executable,
}


# ----------------------------------------------------------------------------- resolution

_NODE_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NS_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def prefix_namespace(base: str | None, ns: str | None) -> str | None:
    """launch_ros's rule: a relative ``ns`` goes below ``base``; the result is absolute, no trailing '/'."""
    if base is None and ns is None:
        return None
    if ns is None:
        combined = base
    elif not base or ns.startswith("/"):
        combined = ns
    else:
        combined = ("" if base == "/" else base) + "/" + ns
    if combined != "/":
        combined = combined.rstrip("/")
    return combined if combined.startswith("/") else "/" + combined


def namespace_problem(ns: str) -> str | None:
    """Why ``ns`` is not a valid absolute ROS namespace (rcl rules), or None."""
    if ns == "/":
        return None
    if not ns.startswith("/"):
        return "must be absolute"
    if ns.endswith("/"):
        return "must not end with '/'"
    for token in ns[1:].split("/"):
        if not token:
            return "must not contain '//'"
        if not _NS_TOKEN.fullmatch(token):
            return f"{token!r}: a namespace token is letters, digits and '_', not starting with a digit"
    return None


def encode_parameter_value(value) -> str:
    """A parameter value as YAML for ``-p NAME:=VALUE`` (strings quoted where YAML would retype them)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf"), allow_unicode=True)
    text = text.rstrip("\n")
    if text.endswith("\n..."):
        text = text[:-4]
    return text.rstrip("\n")


@dataclass
class _Scope:
    configs: dict
    file: str


@dataclass
class Resolution:
    processes: list[ProcessDescription]
    declared: set  # names of every arg visited
    launch_file: LaunchFile


class _Resolver:
    MAX_INCLUDE_DEPTH = 32

    def __init__(self, environ):
        self.environ = dict(os.environ if environ is None else environ)
        self.processes: list[ProcessDescription] = []
        self.declared = set()
        self.cache = {}
        self.depth = 0

    # -- helpers
    def ctx(self, scope: _Scope) -> subs.Context:
        return subs.Context(scope.configs, self.environ, scope.file, executables.find_package_share)

    def ev(self, s: _S, scope: _Scope) -> str:
        try:
            return subs.evaluate(s.parts, self.ctx(scope))
        except (SubstitutionError, LookupFailed) as exc:
            raise LaunchFileError(s.file, s.field, s.raw, str(exc)) from None

    def cond_ok(self, action, scope) -> bool:
        if action.condition is None:
            return True
        kind, s = action.condition
        value = _to_bool(self.ev(s, scope), s)
        return value if kind == "if" else not value

    def timeout(self, scope: _Scope, name: str, default: float, where: _Action) -> float:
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

    # -- walking
    def visit(self, actions, scope: _Scope) -> None:
        for a in actions:
            if not self.cond_ok(a, scope):
                continue
            getattr(self, "do_" + type(a).__name__)(a, scope)

    def do_ArgAction(self, a: ArgAction, scope):
        self.declared.add(a.name)
        if a.name not in scope.configs:
            if a.default is None:
                raise LaunchFileError(
                    a.file, f"{a.field}.name", a.name, f"required launch argument not provided (pass {a.name}:=VALUE)"
                )
            scope.configs[a.name] = self.ev(a.default, scope)
        if a.choices is not None and scope.configs[a.name] not in a.choices:
            raise LaunchFileError(
                a.file,
                f"{a.field}.name",
                scope.configs[a.name],
                f"launch argument {a.name!r} must be one of {a.choices}",
            )

    def do_LetAction(self, a: LetAction, scope):
        scope.configs[self.ev(a.name, scope)] = self.ev(a.value, scope)

    def do_PushNamespaceAction(self, a: PushNamespaceAction, scope):
        pushed = self.ev(a.namespace, scope)
        ns = prefix_namespace(scope.configs.get("ros_namespace"), pushed)
        problem = namespace_problem(ns)
        if problem:
            raise LaunchFileError(a.file, f"{a.field}.namespace", pushed, f"resulting namespace {ns!r} {problem}")
        scope.configs["ros_namespace"] = ns

    def do_GroupAction(self, a: GroupAction, scope):
        keep = {}
        for n, v in a.keep:
            keep[self.ev(n, scope)] = self.ev(v, scope)
        if not a.scoped:
            scope.configs.update(keep)
            self.visit(a.children, scope)
            return
        configs = dict(scope.configs) if a.forwarding else {}
        configs.update(keep)
        self.visit(a.children, _Scope(configs, scope.file))

    def do_IncludeAction(self, a: IncludeAction, scope):
        path = self.ev(a.file_attr, scope)
        full = os.path.abspath(path)  # like ros2 launch: a relative path is relative to the working directory
        if not os.path.isfile(full):
            raise LaunchFileError(
                a.file,
                f"{a.field}.file",
                path,
                f"included launch file not found ({full}); "
                "a relative path is relative to the working directory: use $(dirname)/...",
            )
        if self.depth >= self.MAX_INCLUDE_DEPTH:
            raise LaunchFileError(a.file, f"{a.field}.file", path, "includes nested too deeply (an include cycle?)")
        if full not in self.cache:
            self.cache[full] = load(full)
        included = self.cache[full]
        # As in ros2 launch, the include's arguments are evaluated once the included file is the current
        # one ($(dirname) in an arg value is the included file's directory), and they are set in the
        # current launch configurations: they stay set after the include (includes are not scoped).
        inner = _Scope(scope.configs, full)
        names = [self.ev(n, inner) for n, _ in a.args]
        for info in included.arguments():
            if not info.conditional and info.default is None and info.name not in names:
                raise LaunchFileError(
                    a.file,
                    f"{a.field}.arg",
                    names,
                    f"the included file {full} requires argument {info.name!r}: add "
                    f"{{name: {info.name}, value: ...}} to the include's arg list",
                )
        for n, v in a.args:
            inner.configs[self.ev(n, inner)] = self.ev(v, inner)
        self.depth += 1
        try:
            self.visit(included.actions, inner)
        finally:
            self.depth -= 1

    def do_ProcessAction(self, a: ProcessAction, scope):
        ev = lambda s: self.ev(s, scope) if s is not None else None
        env = {}
        for n, v in a.env:
            env[ev(n)] = ev(v)
        cwd = ev(a.cwd)
        if cwd is not None and not os.path.isdir(cwd):
            raise LaunchFileError(a.file, f"{a.field}.cwd", cwd, "no such directory")
        respawn = a.respawn if isinstance(a.respawn, bool) else _to_bool(ev(a.respawn), a.respawn)
        desc = ProcessDescription(
            label="",
            cmd=[],
            env=env,
            cwd=cwd,
            respawn=respawn,
            respawn_delay=a.respawn_delay or 0.0,
            on_exit_shutdown=a.on_exit_shutdown,
            sigterm_timeout=self.timeout(scope, "sigterm_timeout", DEFAULT_SIGTERM_TIMEOUT, a),
            sigkill_timeout=self.timeout(scope, "sigkill_timeout", DEFAULT_SIGKILL_TIMEOUT, a),
            output=a.output,
            origin=f"{a.file}: {a.field}",
            kind=a.kind,
        )
        if a.kind == "executable":
            cmd = [ev(x) for x in a.cmd]
            desc.cmd = [self.check_command(cmd[0], cwd, a, "cmd"), *cmd[1:]]
            desc.label = ev(a.name) if a.name is not None else os.path.basename(cmd[0])
            self.processes.append(desc)
            return
        desc.cmd = self.node_command(a, scope, desc, cwd)
        self.processes.append(desc)

    def check_command(self, exe: str, cwd: str | None, a: _Action, key: str) -> str:
        if "/" in exe:
            full = exe if os.path.isabs(exe) else os.path.join(cwd or os.getcwd(), exe)
            ok = os.path.isfile(full) and os.access(full, os.X_OK)
        else:
            ok = shutil.which(exe, path=self.environ.get("PATH", os.defpath)) is not None
        if not ok:
            raise LaunchFileError(
                a.file, f"{a.field}.{key}", exe, "executable not found" + ("" if "/" in exe else " on PATH")
            )
        return exe

    def node_command(self, a: ProcessAction, scope: _Scope, desc: ProcessDescription, cwd) -> list:
        ev = lambda s: self.ev(s, scope)
        exe = ev(a.exec)
        if a.pkg is not None:
            pkg = ev(a.pkg)
            try:
                cmd = executables.find_executable(pkg, exe)
            except LookupFailed as exc:
                raise LaunchFileError(a.file, f"{a.field}.exec", exe, str(exc)) from None
            desc.package = pkg
        else:
            cmd = [self.check_command(exe, cwd, a, "exec")]
        desc.executable = exe
        desc.label = ev(a.exec_name) if a.exec_name is not None else os.path.basename(exe)
        cmd += [ev(x) for x in a.args or []]
        if a.ros_args:
            cmd += ["--ros-args"] + [ev(x) for x in a.ros_args]
        cmd.append("--ros-args")
        if a.name is not None:
            name = ev(a.name)
            if not _NODE_NAME.fullmatch(name):
                raise LaunchFileError(
                    a.file, f"{a.field}.name", name, "a node name is letters, digits and '_', not starting with a digit"
                )
            desc.node_name = name
            cmd += ["-r", f"__node:={name}"]
        ns_value = ev(a.namespace) if a.namespace is not None else None
        ns = prefix_namespace(scope.configs.get("ros_namespace"), ns_value)
        if ns is not None:
            problem = namespace_problem(ns)
            if problem:
                raise LaunchFileError(
                    a.file,
                    f"{a.field}.namespace",
                    ns_value if ns_value is not None else ns,
                    f"namespace {ns!r} {problem}",
                )
            desc.namespace = ns
            cmd += ["-r", f"__ns:={ns}"]
        for p in a.params:
            if isinstance(p, _ParamFile):
                path = ev(p.path)
                full = os.path.abspath(os.path.join(cwd, path) if cwd else path)
                if not os.path.isfile(full):
                    raise LaunchFileError(p.path.file, p.path.field, path, "parameter file not found")
                cmd += ["--params-file", full]
            else:
                for name, value in self.flatten_param(p, scope, ""):
                    cmd += ["-p", f"{name}:={encode_parameter_value(value)}"]
        for src, dst in a.remaps:
            cmd += ["-r", f"{ev(src)}:={ev(dst)}"]
        return cmd

    def flatten_param(self, p: _ParamValue, scope, prefix: str):
        name = prefix + self.ev(p.name, scope)
        if not name or any(not t for t in name.split(".")):
            raise LaunchFileError(p.name.file, p.name.field, name, "not a valid parameter name")
        if p.nested:
            out = []
            for q in p.value:
                out += self.flatten_param(q, scope, name + ".")
            return out
        return [(name, self.param_value(p, scope))]

    def param_value(self, p: _ParamValue, scope):
        """launch_ros's typing rules: literal YAML values keep their type; a string with substitutions is
        evaluated and then read as YAML (so '$(var n)' with n=5 is the integer 5)."""

        def one(v):
            if not isinstance(v, _S):
                return v
            text = self.ev(v, scope)
            try:
                out = yaml.safe_load(text)
            except yaml.YAMLError:
                raise LaunchFileError(v.file, v.field, text, "the value is not valid YAML") from None
            if isinstance(out, list):
                uniform = _uniform(out)
                if not out or uniform is None:
                    raise LaunchFileError(v.file, v.field, text, "must give a non-empty list of one scalar type")
                return uniform
            if not isinstance(out, (bool, int, float, str)):
                raise LaunchFileError(
                    v.file, v.field, text, f"must give a string, number, boolean or list, got {_type_name(out)}"
                )
            return out

        if isinstance(p.value, list):
            values = [one(v) for v in p.value]
            uniform = _uniform(values)
            if uniform is None:
                raise LaunchFileError(
                    p.file, f"{p.field}.value", values, "a list parameter must hold items of one type"
                )
            return uniform
        return one(p.value)


def resolve(launch, cli_args: dict | None = None, environ=None) -> Resolution:
    """Visit a launch file (a path or a :class:`LaunchFile`) with ``name:=value`` arguments."""
    lf = launch if isinstance(launch, LaunchFile) else load(launch)
    r = _Resolver(environ)
    configs = dict(cli_args or {})
    r.visit(lf.actions, _Scope(configs, lf.path))
    return Resolution(r.processes, r.declared, lf)


def parse_cli_arguments(items) -> dict:
    """``['a:=1', 'b:=x y']`` -> ``{'a': '1', 'b': 'x y'}``."""
    out = {}
    for item in items:
        name, sep, value = item.partition(":=")
        if not sep or not name:
            raise LaunchFileError("command line", "arguments", item, "expected NAME:=VALUE")
        out[name] = value
    return out
