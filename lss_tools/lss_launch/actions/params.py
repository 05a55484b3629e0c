"""A node's ``param`` list: ``{name, value}``, nested ``{name, param: [...]}`` and ``{from: FILE}``.

Parsing checks names and values (also in branches never taken); resolution gives the ``-p`` /
``--params-file`` arguments with launch_ros's typing rules.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import yaml

from lss_launch import substitutions as subs
from lss_launch.entity import Attributes, Entity, SubstText, parse_text, type_name
from lss_launch.errors import LaunchFileError


class ParamAttributes(Attributes):
    name: str = None
    value: Any = None
    param: list[ParamAttributes] = None
    from_: str = None


@dataclass
class ParamFile:
    path: SubstText


@dataclass
class ParamValue:
    name: SubstText
    value: object = None  # scalar | SubstText | list of those | list[ParamValue] (nested)
    nested: bool = False
    file: str = ""
    field: str = ""


def parse_param(p: Entity) -> ParamFile | ParamValue:
    """One item of ``param``."""
    if p.has("from"):
        if p.has("name"):
            raise p.error("name", p.data["name"], "name and from cannot be used together")
        for key in p.data:
            if key != "from":  # value or param: they belong to a named parameter
                raise p.error(key, p.data[key], "a param with from takes no other attribute (allowed: from)")
        return ParamFile(p.subst("from"))
    if not p.has("name"):
        raise p.error("", p.data, "a param needs either name (with value or nested param) or from")
    name = p.subst("name")
    if p.has("value") and p.has("param"):
        raise p.error("param", p.data["param"], "value and nested param cannot be used together")
    if p.has("param"):
        nested = [parse_param(x) for x in p.children("param")]
        if any(isinstance(x, ParamFile) for x in nested):
            raise p.error("param", p.data["param"], "a nested param cannot use from")
        return ParamValue(name, nested, True, p.file, p.field)
    if not p.has("value"):
        raise p.error("value", None, "a param needs a value (or nested param)")
    raw = p.value("value")
    fld = f"{p.field}.value"

    def item(v, where):
        if isinstance(v, (bool, int, float)):
            return v
        if isinstance(v, str):
            s = parse_text(v, p.file, where)
            return s if subs.has_substitutions(s.parts) else v
        raise LaunchFileError(
            p.file,
            where,
            v,
            f"a parameter value must be a string, number, boolean or a list of them, got {type_name(v)}",
        )

    if isinstance(raw, list):
        if not raw:
            raise p.error("value", raw, "an empty list has no parameter type")
        value = [item(v, f"{fld}[{i}]") for i, v in enumerate(raw)]
        if _uniform([v for v in value if not isinstance(v, SubstText)]) is None:
            raise p.error("value", raw, "a list parameter must hold items of one type")
    else:
        value = item(raw, fld)
    return ParamValue(name, value, False, p.file, p.field)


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


def encode_parameter_value(value) -> str:
    """A parameter value as YAML for ``-p NAME:=VALUE`` (strings quoted where YAML would retype them)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=float("inf"), allow_unicode=True)
    text = text.rstrip("\n")
    if text.endswith("\n..."):
        text = text[:-4]
    return text.rstrip("\n")


def parameter_arguments(params: list, context, scope, cwd: str | None) -> list[str]:
    """The ``--params-file FILE`` / ``-p NAME:=YAML`` arguments of ``params``, in order."""
    out: list[str] = []
    for p in params:
        if isinstance(p, ParamFile):
            path = context.evaluate(p.path, scope)
            full = os.path.abspath(os.path.join(cwd, path) if cwd else path)
            if not os.path.isfile(full):
                raise LaunchFileError(p.path.file, p.path.field, path, "parameter file not found")
            out += ["--params-file", full]
        else:
            for name, value in _flatten(p, context, scope, ""):
                out += ["-p", f"{name}:={encode_parameter_value(value)}"]
    return out


def _flatten(p: ParamValue, context, scope, prefix: str) -> list:
    name = prefix + context.evaluate(p.name, scope)
    if not name or any(not t for t in name.split(".")):
        raise LaunchFileError(p.name.file, p.name.field, name, "not a valid parameter name")
    if p.nested:
        out = []
        for q in p.value:
            out += _flatten(q, context, scope, name + ".")
        return out
    return [(name, _value(p, context, scope))]


def _value(p: ParamValue, context, scope):
    """launch_ros's typing rules: literal YAML values keep their type; a string with substitutions is
    evaluated and then read as YAML (so '$(var n)' with n=5 is the integer 5)."""

    def one(v):
        if not isinstance(v, SubstText):
            return v
        text = context.evaluate(v, scope)
        if text == "":
            return ""  # as launch_ros reads it (ros2/launch_ros#300): an empty result is the empty string, not None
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
                v.file, v.field, text, f"must give a string, number, boolean or list, got {type_name(out)}"
            )
        return out

    if isinstance(p.value, list):
        values = [one(v) for v in p.value]
        uniform = _uniform(values)
        if uniform is None:
            raise LaunchFileError(p.file, f"{p.field}.value", values, "a list parameter must hold items of one type")
        return uniform
    return one(p.value)
