"""The control laws a run may name: built-ins plus the entry-point group.

Laws register under the Python entry-point group ``lss.control_laws``
(name -> ControlLaw subclass); the built-ins of :data:`BUILTIN_LAWS` are
known without it. Only registered names can be created: no code is imported
from a name given in a request.

A law's parameters travel as text (a node parameter, a process argument):
:func:`law_params_text` writes ``'a=1.0,b.c=2.5'`` and
:func:`parse_law_params` reads it back.
"""

from __future__ import annotations

from collections.abc import Mapping
from importlib.metadata import entry_points

from lss_core.control.base import ControlLaw
from lss_core.control.consensus_pd import ConsensusPD
from lss_core.control.simple_laws import DirectVelocityFeedback, Off, PDLocal

ENTRY_POINT_GROUP = "lss.control_laws"

BUILTIN_LAWS = {cls.name: cls for cls in (ConsensusPD, PDLocal, Off, DirectVelocityFeedback)}


def registered_laws() -> dict[str, object]:
    """Name -> law class (built-ins) or entry point (others, loaded on use)."""
    laws: dict[str, object] = dict(BUILTIN_LAWS)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        laws.setdefault(ep.name, ep)
    return laws


def law_class(name: str) -> type:
    laws = registered_laws()
    if name not in laws:
        raise ValueError(f"control law {name!r} is not registered (known: {', '.join(sorted(laws))})")
    cls = laws[name]
    if not isinstance(cls, type):
        cls = cls.load()
    if not (isinstance(cls, type) and issubclass(cls, ControlLaw)):
        raise ValueError(f"control law {name!r}: its entry point is not a ControlLaw subclass")
    return cls


def create_law(name: str, parameters: Mapping[str, float] | None = None) -> ControlLaw:
    """An instance of the law registered as ``name`` with flat ``parameters``."""
    return law_class(name)(**dict(parameters or {}))


def law_params_text(params: Mapping[str, float] | None) -> str:
    """{name: value} -> ``'a=1.0,b=2.0'`` (sorted by name); repr keeps every digit."""
    return ",".join(f"{k}={float(v)!r}" for k, v in sorted((params or {}).items()))


def parse_law_params(text: str) -> dict[str, float]:
    """``'a=1,b.c=2.5'`` -> ``{'a': 1.0, 'b.c': 2.5}``; ValueError on a malformed item."""
    out: dict[str, float] = {}
    for item in filter(None, (x.strip() for x in text.split(","))):
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ValueError(f"law_params item {item!r} must be name=number")
        out[key.strip()] = float(value)
    return out
