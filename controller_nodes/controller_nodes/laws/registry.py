"""The control laws a run may name: built-ins plus the entry-point group.

Laws register under the Python entry-point group ``lss.control_laws``
(name -> ControlLaw subclass; this package registers its built-ins there
too). Only registered names can be created: no code is imported from a name
given in a request.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Dict, Mapping, Optional

from .base import ControlLaw
from .consensus_pd import ConsensusPD
from .simple_laws import DirectVelocityFeedback, Off, PDLocal

ENTRY_POINT_GROUP = "lss.control_laws"

_BUILTIN = {cls.name: cls for cls in (ConsensusPD, PDLocal, Off, DirectVelocityFeedback)}


def registered_laws() -> Dict[str, object]:
    """Name -> law class (built-ins) or entry point (others, loaded on use)."""
    laws: Dict[str, object] = dict(_BUILTIN)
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


def flatten_gains(gains: Optional[Mapping[str, Mapping[str, float]]]) -> Dict[str, float]:
    """{position: {gain: value}} -> {"position.gain": value}."""
    return {f"{pos}.{g}": float(v) for pos, values in (gains or {}).items() for g, v in values.items()}


def create_law(name: str, parameters: Optional[Mapping[str, float]] = None) -> ControlLaw:
    """An instance of the law registered as ``name`` with flat ``parameters``."""
    return law_class(name)(**dict(parameters or {}))
