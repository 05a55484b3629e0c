"""The distributed cooperative (consensus) PD law of Eq. 23 with the gains of Eq. 24.

    U_i = Kp_i y_i + Kd_i ẏ_i + Σ_{j∈N(i)} [ Kc (y_i - y_j) + Kcd (ẏ_i - ẏ_j) ]

(MODEL.md section 6: the consensus Laplacian form of Eq. 23.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

from .base import POSITIONS, ControlLaw, Measurement


@dataclass(frozen=True)
class PDGains:
    """Gains of one position: kp (N/m), kd (N·s/m), kc (N/m), kcd (N·s/m)."""

    kp: float
    kd: float
    kc: float
    kcd: float

    def __post_init__(self):
        for name in ("kp", "kd", "kc", "kcd"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f"gain {name} = {value!r}: must be a finite number")


#: Eq. 24 of the paper: Kd = 50 N·s/m on the last substructure, 5 elsewhere.
PAPER_GAINS: Mapping[str, PDGains] = {
    "first": PDGains(kp=100.0, kd=5.0, kc=10.0, kcd=1.0),
    "middle": PDGains(kp=100.0, kd=5.0, kc=10.0, kcd=1.0),
    "last": PDGains(kp=100.0, kd=50.0, kc=10.0, kcd=1.0),
}


def consensus_pd(gains: PDGains, own: Measurement, neighbours: Sequence[Measurement]) -> float:
    """Eq. 23 for one substructure, N. Neighbour terms summed in the given order."""
    u = gains.kp * own.y + gains.kd * own.ydot
    for nb in neighbours:
        u += gains.kc * (own.y - nb.y) + gains.kcd * (own.ydot - nb.ydot)
    return u


class ConsensusPD(ControlLaw):
    """Eq. 23 with position-dependent gains (default: Eq. 24).

    Parameters
    ----------
    gains : mapping position -> PDGains, optional
        Gains for "first", "middle" and "last"; defaults to :data:`PAPER_GAINS`.
    """

    name = "pd_consensus"

    def __init__(self, gains: Mapping[str, PDGains] | None = None) -> None:
        gains = dict(PAPER_GAINS if gains is None else gains)
        missing = [p for p in POSITIONS if p not in gains]
        if missing:
            raise ValueError(f"gains for positions {missing} missing")
        super().__init__()
        self.gains = gains

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        return consensus_pd(self.gains[position], own, neighbours)
