"""Poles of a stage's model: natural frequencies, damping ratios, stability.

A pole λ (rad/s) of an oscillatory mode comes with its conjugate; each pair
is one mode with natural frequency |λ| / 2π (Hz) and damping ratio
ζ = -Re λ / |λ| (1 for a real negative pole, negative when it grows).
Small models are solved densely (every pole); large ones in shift-invert
mode at σ = 0 on the sparse descriptor form, which returns the poles of
smallest magnitude: the lowest modes, which for stiffness-proportional
damping (ζ = β ω / 2) are also the least damped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lss_core.linear.state_space import StateSpaceModel

#: States up to which every pole is computed densely.
DENSE_POLE_LIMIT = 1200


@dataclass
class StagePoles:
    """The lowest modes of one stage's model, ascending in frequency.

    frequency_hz, damping_ratio : ndarray, shape (n_modes,)
    poles : ndarray of complex, shape (n_modes,), rad/s (the member of each pair with Im ≥ 0)
    all_poles : bool
        Every pole of the model was computed (dense), not only the lowest.
    """

    stage: int
    frequency_hz: np.ndarray
    damping_ratio: np.ndarray
    poles: np.ndarray
    all_poles: bool
    least_damped: int  # index into the arrays of the mode with the smallest ζ
    max_real_part: float  # rad/s, of every pole computed

    @property
    def stable(self) -> bool:
        return self.max_real_part < 0.0

    def as_dict(self, count: int | None = None) -> dict:
        n = self.frequency_hz.size if count is None else min(count, self.frequency_hz.size)
        return {
            "stage": self.stage,
            "stable": bool(self.stable),
            "max_real_part_rad_s": float(self.max_real_part),
            "all_poles_computed": bool(self.all_poles),
            "least_damped": {
                "frequency_hz": float(self.frequency_hz[self.least_damped]),
                "damping_ratio": float(self.damping_ratio[self.least_damped]),
            },
            "modes": [
                {
                    "frequency_hz": float(self.frequency_hz[i]),
                    "damping_ratio": float(self.damping_ratio[i]),
                    "pole_real": float(self.poles[i].real),
                    "pole_imag": float(self.poles[i].imag),
                }
                for i in range(n)
            ],
        }


def _one_per_pair(values: np.ndarray) -> np.ndarray:
    """Keep real poles and the Im > 0 member of each conjugate pair."""
    scale = max(np.abs(values).max(), 1e-300)
    return values[values.imag >= -1e-12 * scale]


def model_poles(model: StateSpaceModel, count: int = 6) -> StagePoles:
    """The poles of ``model`` (open or closed loop) and its lowest ``count`` modes (at least)."""
    n = model.n_states
    if n <= DENSE_POLE_LIMIT or not (model.is_sparse or model.mass is not None):
        dense = model.dense()
        values = la.eigvals(dense.a)
        everything = True
    else:
        k = min(2 * count + 6, n - 2)
        a = sp.csc_matrix(model.a)
        mass = sp.csc_matrix(model.mass) if model.mass is not None else None
        values = spla.eigs(a, k=k, M=mass, sigma=0.0, which="LM", return_eigenvectors=False, tol=1e-12)
        everything = False
    max_real = float(values.real.max())
    values = _one_per_pair(values)
    magnitude = np.abs(values)
    order = np.argsort(magnitude)
    values, magnitude = values[order], magnitude[order]
    if not everything:
        values, magnitude = values[:count], magnitude[:count]
    zeta = -values.real / np.where(magnitude > 0, magnitude, 1.0)
    return StagePoles(
        stage=model.stage,
        frequency_hz=magnitude / (2 * np.pi),
        damping_ratio=zeta,
        poles=values,
        all_poles=everything,
        least_damped=int(np.argmin(zeta)),
        max_real_part=max_real,
    )
