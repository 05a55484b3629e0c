"""Configuration schemas: pydantic v2 models whose errors become :class:`InputError`.

Every configuration format (assembly plans, the substructure seed, launch
file entities) is a tree of :class:`Schema` models: ``extra="forbid"``
rejects unknown keys, field constraints check ranges, and
:func:`validate` turns the first validation error into an ``InputError``
that names the file, the dotted field path and the value, as every other
bad input in the project does.

Cross-field checks live in the models' validators; they report a field
below the model they run in with :func:`field_error` (path relative to that
model, the offending value and the reason), so the InputError still names
the exact field and value. Validators that need outside facts (the
registered types of a database, a sequence look-up) read them from the
validation ``context`` given to :func:`validate`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Annotated, Any, ClassVar, TypeVar

from pydantic import BaseModel, ConfigDict, Field, Strict, TypeAdapter, ValidationError, model_validator

from lss_core.errors import InputError

M = TypeVar("M")

#: A finite real number (int or float, not bool, not a numeric string), as float.
Real = Annotated[float, Strict(), Field(allow_inf_nan=False)]
#: An integer (not bool, not a float such as 3.0).
Integer = Annotated[int, Strict()]
#: true or false (not "yes", not 1).
Boolean = Annotated[bool, Strict()]


class Schema(BaseModel):
    """Base of the project's configuration models: unknown keys are errors, values are not coerced
    across kinds (a string is not a number), and models are immutable once validated.

    A subclass that sets ``list_allowed_keys = True`` names its allowed keys in the
    reason for an unknown key (``unknown key; allowed fields here: a, b``).
    """

    model_config = ConfigDict(extra="forbid", strict=False, frozen=True, populate_by_name=True)

    list_allowed_keys: ClassVar[bool] = False

    @model_validator(mode="before")
    @classmethod
    def _unknown_keys(cls, data: Any) -> Any:
        if cls.list_allowed_keys and isinstance(data, dict):
            allowed = [f.alias or name for name, f in cls.model_fields.items()]
            for key in data:
                if key not in allowed:
                    raise field_error((key,), data[key], f"unknown key; allowed fields here: {', '.join(allowed)}")
        return data


class FieldError(ValueError):
    """Raised by a validator about the field ``path`` (relative to its model) holding ``value``.

    Pydantic keeps the exception in the error's context; :func:`validate` reports it as
    InputError(source, prefix.model.path, value, reason).
    """

    def __init__(self, path: Sequence[str | int], value: Any, reason: str) -> None:
        super().__init__(reason)
        self.path, self.value, self.reason = tuple(path), value, reason


def field_error(path: Sequence[str | int], value: Any, reason: str) -> FieldError:
    """The :class:`FieldError` for a validator to raise (``raise field_error(("end",), 1.0, "before start")``)."""
    return FieldError(path, value, reason)


def _dotted(prefix: str, loc) -> str:
    parts = [prefix] if prefix else []
    for item in loc:
        if isinstance(item, int):
            parts[-1:] = [f"{parts[-1]}[{item}]"] if parts else [f"[{item}]"]
        else:
            parts.append(str(item))
    return ".".join(parts)


def _data_path(loc: Sequence, data: Any) -> list:
    """``loc`` without pydantic's own elements: validator names, union tags and dict-key markers.

    A union tag is recognised against the input: it is a string element that is not a key of
    the mapping it would index (and is not the last element, which may name a missing key).
    """
    out: list = []
    node = data
    for i, item in enumerate(loc):
        if isinstance(item, str) and (item.startswith(("function-", "tagged-union")) or item == "[key]"):
            continue
        last = i == len(loc) - 1
        if isinstance(item, str) and isinstance(node, dict) and item not in node and not last:
            continue  # a union tag
        if isinstance(item, str) and node is not None and not isinstance(node, dict):
            continue  # a union member's name (``int``, ``literal['a','b']``) below a value
        out.append(item)
        if isinstance(node, dict):
            node = node.get(item)
        elif isinstance(node, list) and isinstance(item, int) and 0 <= item < len(node):
            node = node[item]
        else:
            node = None
    return out


def input_error(source: str, prefix: str, exc: ValidationError, data: Any = None) -> InputError:
    """The first error of ``exc`` as an InputError(source, prefix.field.path, value, reason).

    ``data`` (the validated input) lets union tags be told apart from field names in the path.
    """
    err = exc.errors(include_url=False)[0]
    ctx = err.get("ctx") or {}
    loc = list(err["loc"])
    value: Any = None if err["type"] == "missing" else err.get("input")
    reason = err["msg"]
    if isinstance(ctx.get("error"), FieldError):
        loc += list(ctx["error"].path)
        value, reason = ctx["error"].value, ctx["error"].reason
    elif err["type"] == "extra_forbidden":
        reason = "unknown key"
    loc = _data_path(loc, data)
    if err["type"] in ("union_tag_invalid", "union_tag_not_found"):
        key = str(ctx.get("discriminator", "")).strip("'")
        loc.append(key)
        value = ctx.get("tag")
        tags = str(ctx.get("expected_tags", "")).replace("'", "")
        reason = f"must be one of: {tags}" if tags else "required: it says which kind of entry this is"
    elif err["type"] == "value_error" and reason.startswith("Value error, "):
        reason = reason[len("Value error, ") :]
    return InputError(source, _dotted(prefix, loc), value, reason)


def validate(model: type[M] | Any, data: Any, source: str, prefix: str = "", context: dict | None = None) -> M:
    """``model.model_validate(data)``, with a validation error raised as :class:`InputError`.

    ``model`` is a :class:`Schema` subclass or any type pydantic validates (a union of models);
    ``context`` is handed to the models' validators.
    """
    try:
        if isinstance(model, type) and issubclass(model, BaseModel):
            return model.model_validate(data, context=context)
        return TypeAdapter(model).validate_python(data, context=context)
    except ValidationError as exc:
        raise input_error(source, prefix, exc, data) from None
