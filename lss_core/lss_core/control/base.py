"""What every control law provides (ROS-free).

A law computes U_i (N) of Eq. 23 for one substructure i from the sampled
measurements of step k: its own (y_i, ẏ_i) and those of its neighbours.
The plant applies the force -U_i on the actuator frame (docs/model.md section 4).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

#: Positions of a substructure in the chain; gains may differ by position.
POSITIONS = ("first", "middle", "last")

#: Largest gain a law accepts unless it declares other BOUNDS, N/m or N s/m: 10^4 times the
#: largest gain of Eq. 24 (Kp = 100 N/m), far beyond what a step of 0.01 s resolves.
MAX_GAIN = 1.0e6

#: Bounds of every gain unless a law declares others: finite, non-negative, at most MAX_GAIN.
GAIN_BOUNDS = (0.0, MAX_GAIN)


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

    A subclass sets ``name``, ``description`` and ``PARAMETERS`` (flat
    parameter name -> (default, description with unit)) and implements
    :meth:`compute`. ``ALIASES`` may map a short name to several parameters
    (``kp`` -> ``first.kp``, ``middle.kp``, ``last.kp``). Parameters are
    floats; unknown names and values that are not finite or outside
    ``BOUNDS`` (inclusive (low, high) per parameter name; default
    :data:`GAIN_BOUNDS`: 0 .. 1e6 in the parameter's unit) raise ValueError.
    ``LINEAR`` declares U_i a static linear function of the own and the
    neighbours' (y, ẏ) with no offset and no memory; only such laws can be
    closed in a linear model (:mod:`lss_core.linear.feedback`).
    """

    name = "base"
    LINEAR = False
    description = ""
    PARAMETERS: Mapping[str, tuple[float, str]] = {}
    ALIASES: Mapping[str, tuple[str, ...]] = {}
    BOUNDS: Mapping[str, tuple[float, float]] = {}

    @classmethod
    def bounds(cls, key: str) -> tuple[float, float]:
        """Inclusive (low, high) of parameter ``key`` (an alias: of the parameters it sets)."""
        targets = cls.ALIASES.get(key, (key,))
        lows, highs = zip(*(cls.BOUNDS.get(t, GAIN_BOUNDS) for t in targets))
        return max(lows), min(highs)

    @classmethod
    def parameter_error(cls, key: str, value) -> str | None:
        """Why ``value`` is no valid value of parameter ``key`` (a known name), or None."""
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            return f"law {cls.name}: parameter {key} = {value!r} must be a finite number"
        low, high = cls.bounds(key)
        if not low <= value <= high:
            return f"law {cls.name}: parameter {key} = {value!r} must be in [{low:g}, {high:g}]"
        return None

    def __init__(self, **parameters: float) -> None:
        values: dict[str, float] = {k: float(d) for k, (d, _) in self.PARAMETERS.items()}
        for key, value in parameters.items():
            targets = self.ALIASES.get(key, (key,))
            if any(t not in self.PARAMETERS for t in targets):
                allowed = sorted(set(self.PARAMETERS) | set(self.ALIASES))
                raise ValueError(
                    f"law {self.name}: unknown parameter {key!r} (allowed: {', '.join(allowed) or 'none'})"
                )
            reason = self.parameter_error(key, value)
            if reason:
                raise ValueError(reason)
            for t in targets:
                values[t] = float(value)
        self.parameters: Mapping[str, float] = values

    def compute(self, own: Measurement, neighbours: Sequence[Measurement], position: str) -> float:
        """U_i in newtons for this step."""
        raise NotImplementedError

    def same_as(self, other: ControlLaw) -> bool:
        """Same law with the same parameters (a switch to it changes nothing)."""
        return type(self) is type(other) and dict(self.parameters) == dict(other.parameters)


def positional(
    gains: Mapping[str, Mapping[str, float]], units: Mapping[str, str], what: str
) -> dict[str, tuple[float, str]]:
    """PARAMETERS of a position-dependent law: ``<position>.<gain>`` for every position."""
    return {
        f"{pos}.{g}": (float(v), f"{what} {g} on the {pos} substructure, {units[g]}")
        for pos in POSITIONS
        for g, v in gains[pos].items()
    }
