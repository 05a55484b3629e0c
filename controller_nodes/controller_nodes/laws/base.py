"""What every control law provides (ROS-free).

A law computes U_i (N) of Eq. 23 for one substructure i from the sampled
measurements of step k: its own (y_i, ẏ_i) and those of its neighbours.
The plant applies the force -U_i on the actuator frame (MODEL.md section 4).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

#: Positions of a substructure in the chain; gains may differ by position.
POSITIONS = ("first", "middle", "last")


@dataclass(frozen=True)
class Measurement:
    """Sampled outputs of one substructure at t_k: y (m) and ẏ (m/s)."""

    y: float
    ydot: float


def position_of(index: int, n_substructures: int) -> str:
    """Position of 1-based substructure ``index`` among ``n_substructures``.

    The last (most recently assembled) substructure is "last" even when it
    is also the first (a one-substructure structure).
    """
    if not 1 <= index <= n_substructures:
        raise ValueError(f"substructure {index} is not among 1..{n_substructures}")
    if index == n_substructures:
        return "last"
    return "first" if index == 1 else "middle"


class ControlLaw:
    """Base class of control laws.

    Subclasses set ``name`` and implement :meth:`compute`. ``parameters``
    maps parameter names to floats; laws validate them in ``__init__``.
    """

    name = "base"

    def __init__(self, **parameters: float) -> None:
        self.parameters: Mapping[str, float] = dict(parameters)

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        """U_i in newtons for this step."""
        raise NotImplementedError
