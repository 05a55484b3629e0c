"""Errors for bad input: they name the file, the field and the value."""

from __future__ import annotations

import reprlib

#: Longest value an error message shows, in characters; a longer one is cut with "...".
MAX_SHOWN = 200

_repr = reprlib.Repr()
_repr.maxlevel, _repr.maxlist, _repr.maxtuple, _repr.maxdict, _repr.maxset = 4, 12, 12, 12, 12
_repr.maxstring, _repr.maxother, _repr.maxlong = MAX_SHOWN, MAX_SHOWN, 40


def shown_value(value) -> str:
    """``value`` as an error message shows it: ``repr`` bounded in depth, items and length.

    A value from a file may be huge (an expanded YAML alias, a 5000-digit integer): the message
    must not cost more than the error it reports.
    """
    if value is None:
        return "missing"
    try:
        text = _repr.repr(value)
    except (ValueError, RecursionError):  # e.g. an int beyond Python's digit limit for str()
        text = f"<{type(value).__name__} too large to show>"
    return text if len(text) <= MAX_SHOWN else text[: MAX_SHOWN - 3] + "..."


class InputError(ValueError):
    """Bad user input (a YAML file, a plan, a database entry, an option).

    Parameters
    ----------
    source : str
        The file (or other source, e.g. ``"--h"``) the bad value came from.
    field : str
        Dotted path of the offending field, e.g.
        ``"substructure_types.truss_bay13.material.youngs_modulus"``.
    value : object
        The value found (``None`` prints as "missing").
    reason : str
        What is wrong with it, e.g. ``"must be a positive number"``.
    """

    def __init__(self, source, field, value, reason):
        self.source = str(source)
        self.field = str(field)
        self.value = value
        self.reason = str(reason)
        super().__init__(f"{self.source}: {self.field} = {shown_value(value)}: {self.reason}")
