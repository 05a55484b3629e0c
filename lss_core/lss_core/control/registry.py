"""The control laws a run may name: built-ins plus the entry-point group.

Laws register under the Python entry-point group ``lss.control_laws``
(name -> ControlLaw subclass); the built-ins of :data:`BUILTIN_LAWS` are
known without it. Only registered names can be created: no code is imported
from a name given in a request.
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
    """The law class registered as ``name``; ValueError naming the known ones when there is none.

    A built-in name is the built-in law whatever the entry points say (:func:`registered_laws` lets
    the built-ins win), so it is answered without scanning the installed distributions' entry
    points (~20 ms a call in this venv, paid by every plan check and every controller node).
    """
    if name in BUILTIN_LAWS:
        return BUILTIN_LAWS[name]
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
