"""The distributed cooperative (consensus) PD law of Eq. 23 with the gains of Eq. 24.

    U_i = Kp_i y_i + Kd_i ẏ_i + Σ_{j∈N(i)} [ Kc (y_i - y_j) + Kcd (ẏ_i - ẏ_j) ]

(docs/model.md section 6: the consensus Laplacian form of Eq. 23.)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from lss_core.control.base import (
    POSITIONS,
    ControlLaw,
    Measurement,
    NeighbourBatch,
    batch_arrays,
    position_codes,
    positional,
    vectorizes,
)


@dataclass(frozen=True)
class PDGains:
    """Gains of one position: kp (N/m), kd (N·s/m), kc (N/m), kcd (N·s/m)."""

    kp: float
    kd: float
    kc: float
    kcd: float


#: Eq. 24 of the paper: Kd = 50 N·s/m on the last substructure, 5 elsewhere.
PAPER_GAINS: Mapping[str, PDGains] = {
    "first": PDGains(kp=100.0, kd=5.0, kc=10.0, kcd=1.0),
    "middle": PDGains(kp=100.0, kd=5.0, kc=10.0, kcd=1.0),
    "last": PDGains(kp=100.0, kd=50.0, kc=10.0, kcd=1.0),
}

GAIN_UNITS = {"kp": "N/m", "kd": "N s/m", "kc": "N/m", "kcd": "N s/m"}


def consensus_pd(gains: PDGains, own: Measurement, neighbours: Sequence[Measurement]) -> float:
    """Eq. 23 for one substructure, N. Neighbour terms summed in the given order."""
    u = gains.kp * own.y + gains.kd * own.ydot
    for nb in neighbours:
        u += gains.kc * (own.y - nb.y) + gains.kcd * (own.ydot - nb.ydot)
    return u


class ConsensusPD(ControlLaw):
    """Eq. 23 with position-dependent gains (default: Eq. 24).

    Parameters ``<position>.<gain>`` (e.g. ``last.kd``); ``kp``, ``kd``,
    ``kc``, ``kcd`` set a gain for every position.
    """

    name = "pd_consensus"
    LINEAR = True
    description = "Eq. 23: PD on own y plus consensus terms with the neighbours (gains of Eq. 24)"
    PARAMETERS = positional({p: g.__dict__ for p, g in PAPER_GAINS.items()}, GAIN_UNITS, "Eq. 23")
    ALIASES = {g: tuple(f"{p}.{g}" for p in POSITIONS) for g in GAIN_UNITS}

    def __init__(self, **parameters: float) -> None:
        super().__init__(**parameters)
        self.gains = {p: PDGains(**{g: self.parameters[f"{p}.{g}"] for g in GAIN_UNITS}) for p in POSITIONS}

        #: (3, 4) float64: row = position code (the order of POSITIONS), columns kp, kd, kc, kcd.
        self._gain_table = np.array([[getattr(self.gains[p], g) for g in GAIN_UNITS] for p in POSITIONS])

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        return consensus_pd(self.gains[position], own, neighbours)

    @vectorizes(compute)
    def compute_batch(self, y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
        """Eq. 23 for n substructures (see :meth:`ControlLaw.compute_batch`), N, shape (n,).

        The operations of :func:`consensus_pd` in its order, on whole columns:
        kp y + kd ẏ, then for neighbour column c, where a row has it, u + (kc (y - y_c) + kcd (ẏ - ẏ_c));
        rows without that neighbour keep u untouched (no + 0.0, which would turn -0.0 into 0.0).
        """
        if type(self).compute is not ConsensusPD.compute:
            return self._generic_batch(y, ydot, neighbours, positions)
        y, ydot = batch_arrays(y, ydot, neighbours)
        codes = position_codes(positions, y.shape[0])
        kp, kd, kc, kcd = self._gain_table[codes].T  # columns in the order of GAIN_UNITS
        with np.errstate(all="ignore"):  # inf and NaN propagate as in Python floats, without warnings
            u = kp * y + kd * ydot
            for c in range(neighbours.y.shape[1]):
                term = kc * (y - neighbours.y[:, c]) + kcd * (ydot - neighbours.ydot[:, c])
                has = neighbours.count > c
                u = u + term if has.all() else np.where(has, u + term, u)
        return u
