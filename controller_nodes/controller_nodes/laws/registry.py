"""The control laws a run may name: built-ins plus the entry-point group.

Third-party laws register under the Python entry-point group
``lss.control_laws`` (name -> ControlLaw subclass). Only registered names
can be created: no code is imported from a name given in a request.
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import Dict, Mapping, Optional

from .base import ControlLaw
from .consensus_pd import ConsensusPD, PDGains

ENTRY_POINT_GROUP = "lss.control_laws"

_BUILTIN = {ConsensusPD.name: ConsensusPD}


def registered_laws() -> Dict[str, type]:
    """Name -> law class, built-ins first, then the entry-point group."""
    laws = dict(_BUILTIN)
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        if ep.name not in laws:
            laws[ep.name] = ep
    return laws


def create_law(name: str, gains: Optional[Mapping[str, Mapping[str, float]]] = None) -> ControlLaw:
    """An instance of the law registered as ``name``.

    ``gains`` maps position ("first", "middle", "last") to gain values
    overriding the law's defaults.
    """
    laws = registered_laws()
    if name not in laws:
        raise ValueError(f"control law {name!r} is not registered (known: {', '.join(sorted(laws))})")
    cls = laws[name]
    if not isinstance(cls, type):
        cls = cls.load()
    if cls is ConsensusPD:
        if gains is None:
            return ConsensusPD()
        from .consensus_pd import PAPER_GAINS

        merged = {pos: PDGains(**{**PAPER_GAINS[pos].__dict__, **dict(gains.get(pos, {}))}) for pos in PAPER_GAINS}
        return ConsensusPD(merged)
    return cls(**({} if gains is None else {"gains": gains}))
