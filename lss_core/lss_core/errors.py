"""Errors for bad input: they name the file, the field and the value."""

from __future__ import annotations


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
        shown = "missing" if value is None else repr(value)
        super().__init__(f"{self.source}: {self.field} = {shown}: {self.reason}")
