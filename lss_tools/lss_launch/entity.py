"""One entity of a launch file (an action or an item of an attribute list) and its checked attributes.

An action declares its attributes as a :class:`lss_core.schema.Schema` model (:class:`Attributes`);
:meth:`Entity.parse` validates the entity's mapping against it with :func:`lss_core.schema.validate`
(unknown, missing and mistyped attributes, also in nested lists such as ``param``), and turns the
validation error into a :class:`LaunchFileError` worded like the launch frontend (``required
attribute of node``, ``must be a string ... (quote it: '5')``), naming the file, the field path
(``launch[0].node.remap[1].to``) and the value. The accessors (:meth:`Entity.subst`,
:meth:`Entity.boolean`, ...) then add what a type cannot say: substitutions parse, literal
attributes hold none, booleans read as ros2 launch reads them.
"""

from __future__ import annotations

import math
import re
import typing
from dataclasses import dataclass

from lss_core.errors import InputError
from lss_core.schema import Schema, validate
from lss_launch import substitutions as subs
from lss_launch.errors import LaunchFileError
from lss_launch.substitutions import SubstitutionError


class Attributes(Schema):
    """Base of the attribute models: strict types (launch_yaml takes YAML types as they are: 5 is not a
    string) and Python-keyword attributes spelled with a trailing ``_`` (``from_`` is ``from``)."""

    model_config = {
        **Schema.model_config,
        "strict": True,
        "populate_by_name": False,
        "alias_generator": lambda n: n.rstrip("_"),
    }


class ConditionAttributes(Attributes):
    """Attributes every action has: ``if`` and ``unless``."""

    if_: str = None
    unless: str = None


class NameValueAttributes(Attributes):
    """An item of ``keep``, ``env`` or an include's ``arg``."""

    name: str
    value: str


#: attributes ros2 launch knows (for some versions) but lss launch does not implement -> hint
KNOWN_UNSUPPORTED_ATTRS = {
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


@dataclass(frozen=True)
class SubstText:
    """A string attribute with its parsed substitutions and where it came from."""

    parts: subs.Parts
    raw: str
    file: str
    field: str


def type_name(value) -> str:
    """How an error message names the YAML type of ``value``."""
    return {
        bool: "a boolean",
        int: "an integer",
        float: "a float",
        list: "a list",
        dict: "a mapping",
        type(None): "empty",
    }.get(type(value), type(value).__name__)


def parse_text(value: str, file: str, field: str) -> SubstText:
    """``value`` with its substitutions parsed (an unknown or malformed one is an error here)."""
    try:
        return SubstText(subs.parse(value), value, file, field)
    except SubstitutionError as exc:
        raise LaunchFileError(file, field, value, str(exc)) from None


def to_bool(text: str, s: SubstText) -> bool:
    """A condition or boolean value as ros2 launch reads it: true/false/1/0, any case."""
    v = text.lower()
    if v in ("true", "1"):
        return True
    if v in ("false", "0"):
        return False
    raise LaunchFileError(s.file, s.field, s.raw if text == s.raw else text, "must be true or false (or 1 or 0)")


def split_command_line(s: SubstText) -> list[SubstText]:
    """An ``args`` / ``cmd`` attribute as one SubstText per argument."""
    try:
        return [SubstText(parts, s.raw, s.file, s.field) for parts in subs.split_command_line(s.parts)]
    except SubstitutionError as exc:
        raise LaunchFileError(s.file, s.field, s.raw, str(exc)) from None


def _fields(model: type[Attributes]) -> dict:
    """attribute name as written in the file -> pydantic field info."""
    return {info.alias or name: info for name, info in model.model_fields.items()}


def _item_model(annotation) -> type[Attributes] | None:
    """The item model of a ``list[SomeAttributes]`` annotation, else None."""
    if typing.get_origin(annotation) is list:
        (item,) = typing.get_args(annotation)
        if isinstance(item, type) and issubclass(item, Attributes):
            return item
    return None


_PATH_TOKEN = re.compile(r"\.([^.\[\]]+)|\[(\d+)\]")


class Entity:
    """The mapping of one entity, validated against its attribute model, with typed accessors."""

    def __init__(self, data: dict, attrs: Attributes, file: str, field: str, kind: str):
        self.data = data
        self.attrs = attrs
        self.file = file
        self.field = field
        self.kind = kind

    @classmethod
    def parse(cls, data: dict, model: type[Attributes], file: str, field: str, kind: str) -> Entity:
        """Validate ``data`` (a mapping) against ``model``; the first problem is a LaunchFileError."""
        try:
            attrs = validate(model, data, file, field)
        except InputError as exc:
            raise _explain(exc, model, data, field, kind) from None
        return cls(data, attrs, file, field, kind)

    # -- accessors
    def error(self, key: str, value, reason: str) -> LaunchFileError:
        return LaunchFileError(self.file, f"{self.field}.{key}" if key else self.field, value, reason)

    def has(self, key: str) -> bool:
        return key in self.data

    def value(self, key: str):
        """The validated value of attribute ``key`` (None if absent)."""
        return getattr(self.attrs, _python_name(type(self.attrs), key))

    def subst(self, key: str) -> SubstText | None:
        value = self.value(key)
        return None if value is None else parse_text(value, self.file, f"{self.field}.{key}")

    def literal(self, key: str) -> str | None:
        """A string attribute that ros2 launch takes literally (no substitutions)."""
        value = self.value(key)
        if value is not None and "$(" in value:
            raise self.error(key, value, "substitutions are not allowed in this attribute")
        return value

    def boolean(self, key: str) -> bool | SubstText | None:
        """bool, or a string (with substitutions) that must give true/false."""
        value = self.value(key)
        if value is None or isinstance(value, bool):
            return value
        s = parse_text(value, self.file, f"{self.field}.{key}")
        if not subs.has_substitutions(s.parts):
            to_bool(value, s)
        return s

    def duration(self, key: str) -> float | None:
        """A float attribute >= 0 (seconds)."""
        raw = self.data.get(key)
        # The model's float type accepts an integer; ros2 launch's YAML frontend does not.
        if isinstance(raw, int) and not isinstance(raw, bool):
            raise self.error(key, raw, _reason_for(float, raw))
        value = self.value(key)
        if value is not None and (not math.isfinite(value) or value < 0):
            raise self.error(key, value, "must be a finite number >= 0")
        return value

    def children(self, key: str) -> list[Entity]:
        """The items of a list-of-mappings attribute (``param``, ``remap``, ...) as entities ([] if absent)."""
        items = self.value(key)
        if items is None:
            return []
        if not items:
            raise self.error(key, self.data[key], _LIST_REASON)
        return [
            Entity(raw, item, self.file, f"{self.field}.{key}[{i}]", key)
            for i, (raw, item) in enumerate(zip(self.data[key], items))
        ]


def name_value_list(e: Entity, key: str) -> list[tuple[SubstText, SubstText]]:
    """``[{name: N, value: V}, ...]`` as (N, V) pairs of parsed strings."""
    return [(x.subst("name"), x.subst("value")) for x in e.children(key)]


def _python_name(model: type[Attributes], key: str) -> str:
    return key if key in model.model_fields else key + "_"


_LIST_REASON = "must be a non-empty list of mappings, e.g. [{name: ..., value: ...}]"


def _reason_for(annotation, value) -> str:
    """The launch frontend's wording for ``value`` not matching an attribute of type ``annotation``."""
    if annotation is float:
        hint = f" (write {value}.0)" if isinstance(value, int) and not isinstance(value, bool) else ""
        return f"must be a float{hint}; ros2 launch's YAML frontend rejects {type_name(value)} here"
    if annotation == (bool | str):
        return f"must be true or false, got {type_name(value)}"
    if _item_model(annotation) is not None:
        return _LIST_REASON
    hint = f" (quote it: '{value}')" if isinstance(value, (bool, int, float)) else ""
    return f"must be a string, got {type_name(value)}{hint}; ros2 launch's YAML frontend accepts only strings here"


def _explain(exc: InputError, model: type[Attributes], data, field: str, kind: str) -> LaunchFileError:
    """Reword a validation error of ``model`` by walking its field path through the nested models."""
    tokens = _PATH_TOKEN.findall(exc.field[len(field) :])
    file = exc.source
    i = 0
    while i < len(tokens):
        key = tokens[i][0]
        fields = _fields(model)
        if key not in fields:  # an attribute the model does not have
            value = data.get(key) if isinstance(data, dict) else None
            if key in KNOWN_UNSUPPORTED_ATTRS:
                reason = (
                    f"{key!r} is a ros2 launch attribute that lss launch does not support"
                    + KNOWN_UNSUPPORTED_ATTRS[key]
                )
            else:
                reason = f"unknown attribute of {kind}"
            return LaunchFileError(file, f"{field}.{key}", value, f"{reason} (allowed: {', '.join(fields)})")
        where = f"{field}.{key}"
        if exc.value is None and exc.reason == "Field required" and i == len(tokens) - 1:
            return LaunchFileError(file, where, None, f"required attribute of {kind}")
        annotation = fields[key].annotation
        value = data.get(key)
        item = _item_model(annotation)
        # Descend into a list item only if the error is inside it (an item that is not a mapping is an
        # error of the whole list, as the frontend reports it).
        if item is not None and i + 2 < len(tokens) and isinstance(value, list):
            index = int(tokens[i + 1][1])
            if isinstance(value[index], dict):
                model, data, field, kind = item, value[index], f"{where}[{index}]", key
                i += 2
                continue
        # A scalar attribute: what follows in the path is pydantic's union member tag, not a field.
        return LaunchFileError(file, where, value, _reason_for(annotation, value))
    return LaunchFileError(file, field, exc.value, exc.reason)
