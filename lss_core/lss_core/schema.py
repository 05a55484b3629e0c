"""Configuration schemas: pydantic v2 models whose errors become :class:`InputError`.

Every configuration format (assembly plans, the substructure seed, launch
file entities) is a tree of :class:`Schema` models: ``extra="forbid"``
rejects unknown keys, field constraints check ranges, and
:func:`validate` turns the first validation error into an ``InputError``
that names the file, the dotted field path and the value, as every other
bad input in the project does.
"""

from __future__ import annotations

from typing import Any, TypeVar

from pydantic import BaseModel, ConfigDict, ValidationError

from lss_core.errors import InputError

M = TypeVar("M", bound=BaseModel)


class Schema(BaseModel):
    """Base of the project's configuration models: unknown keys are errors, values are not coerced
    across kinds (a string is not a number), and models are immutable once validated."""

    model_config = ConfigDict(extra="forbid", strict=False, frozen=True, populate_by_name=True)


def _dotted(prefix: str, loc) -> str:
    parts = [prefix] if prefix else []
    for item in loc:
        if isinstance(item, int):
            parts[-1:] = [f"{parts[-1]}[{item}]"] if parts else [f"[{item}]"]
        else:
            parts.append(str(item))
    return ".".join(parts)


def input_error(source: str, prefix: str, exc: ValidationError) -> InputError:
    """The first error of ``exc`` as an InputError(source, prefix.field.path, value, reason)."""
    err = exc.errors(include_url=False)[0]
    loc = [x for x in err["loc"] if not (isinstance(x, str) and x.startswith(("function-", "tagged-union")))]
    value: Any = None if err["type"] == "missing" else err.get("input")
    reason = err["msg"]
    if err["type"] == "extra_forbidden":
        reason = "unknown key"
    return InputError(source, _dotted(prefix, loc), value, reason)


def validate(model: type[M], data: Any, source: str, prefix: str = "") -> M:
    """``model.model_validate(data)``, with a validation error raised as :class:`InputError`."""
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise input_error(source, prefix, exc) from None
