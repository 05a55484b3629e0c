"""Laws without coordination, for comparisons with Eq. 23.

``pd_local``  U_i = Kp_i y_i + Kd_i ẏ_i (Eq. 23 without the neighbour terms,
              gains of Eq. 24 by position);
``off``       U_i = 0;
``dvf``       direct velocity feedback U_i = g ẏ_i: with a colocated
              actuator and sensor (frame 7) it only removes energy, for any
              g >= 0, a robust baseline for this structure.
"""

from __future__ import annotations

from collections.abc import Sequence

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
from lss_core.control.consensus_pd import PAPER_GAINS


class PDLocal(ControlLaw):
    name = "pd_local"
    LINEAR = True
    description = "PD on own y only (Eq. 23 without the coordination terms), gains of Eq. 24"
    PARAMETERS = positional(
        {p: {"kp": g.kp, "kd": g.kd} for p, g in PAPER_GAINS.items()}, {"kp": "N/m", "kd": "N s/m"}, "local PD"
    )
    ALIASES = {g: tuple(f"{p}.{g}" for p in POSITIONS) for g in ("kp", "kd")}

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        return self.parameters[f"{position}.kp"] * own.y + self.parameters[f"{position}.kd"] * own.ydot

    @vectorizes(compute)
    def compute_batch(self, y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
        """kp y + kd ẏ for n substructures (gains by position), N, shape (n,); neighbours unread."""
        if type(self).compute is not PDLocal.compute:
            return self._generic_batch(y, ydot, neighbours, positions)
        y, ydot = batch_arrays(y, ydot, neighbours)
        codes = position_codes(positions, y.shape[0])
        kp = np.array([self.parameters[f"{p}.kp"] for p in POSITIONS])[codes]
        kd = np.array([self.parameters[f"{p}.kd"] for p in POSITIONS])[codes]
        with np.errstate(all="ignore"):
            return kp * y + kd * ydot


class Off(ControlLaw):
    name = "off"
    LINEAR = True
    description = "no control force (U = 0)"

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        return 0.0

    @vectorizes(compute)
    def compute_batch(self, y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
        """0.0 N for each of n substructures, shape (n,)."""
        if type(self).compute is not Off.compute:
            return self._generic_batch(y, ydot, neighbours, positions)
        y, _ = batch_arrays(y, ydot, neighbours)
        position_codes(positions, y.shape[0])  # the same refusal of an unknown position as the other laws
        return np.zeros(y.shape[0])


class DirectVelocityFeedback(ControlLaw):
    name = "dvf"
    LINEAR = True
    description = "direct velocity feedback U = gain * ydot (colocated: dissipative for gain >= 0)"
    PARAMETERS = {"gain": (50.0, "velocity gain, N s/m")}

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        return self.parameters["gain"] * own.ydot

    @vectorizes(compute)
    def compute_batch(self, y, ydot, neighbours: NeighbourBatch, positions) -> np.ndarray:
        """gain ẏ for n substructures, N, shape (n,)."""
        if type(self).compute is not DirectVelocityFeedback.compute:
            return self._generic_batch(y, ydot, neighbours, positions)
        _, ydot = batch_arrays(y, ydot, neighbours)
        position_codes(positions, ydot.shape[0])
        with np.errstate(all="ignore"):
            return self.parameters["gain"] * ydot
