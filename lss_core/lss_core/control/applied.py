"""What a law's U becomes before it is applied: the one rule the plant and the offline loop share.

A finite U is clipped to ±``u_max`` (the plan's saturation, N). A non-finite
U (a law that failed) is treated as a missing command and replaced by the
timeout policy: ``hold_last`` applies the U of the previous step, ``zero``
applies 0, ``abort`` ends the run. The plant gets the same result by
refusing the non-finite command and substituting it after its timeout
(``lss_core.lockstep.plant_gate``), so a distributed run and ``lss simulate``
agree on what happens when a law produces a non-finite value.
"""

from __future__ import annotations

import math

import numpy as np

from lss_core import defaults


class LawFailure(RuntimeError):
    """A law produced a non-finite U and the policy is ``abort``."""


def saturate(u: float, u_max: float) -> tuple[float, bool]:
    """``u`` clipped to ±``u_max`` (N), and whether it was clipped."""
    if abs(u) > u_max:
        return math.copysign(u_max, u), True
    return u, False


def applied_commands(
    u: np.ndarray, u_last: np.ndarray, u_max: float = defaults.U_MAX, policy: str = defaults.TIMEOUT_POLICY, step=0
) -> tuple[np.ndarray, int, list[int]]:
    """U_k as applied (N, shape (n,)), the number of clips, and the 1-based substructures substituted.

    ``u_last`` is the U applied over the previous step (0 for a substructure
    attached since).
    """
    out = np.array(u, dtype=float)
    bad = ~np.isfinite(out)
    substituted = [int(i) + 1 for i in np.flatnonzero(bad)]
    if substituted and policy == "abort":
        raise LawFailure(f"the law of substructure {substituted[0]} gave U = {out[bad][0]} at step {step}")
    if substituted:
        out[bad] = u_last[bad] if policy == "hold_last" else 0.0
    clipped = np.abs(out) > u_max
    out[clipped] = np.copysign(u_max, out[clipped])
    return out, int(clipped.sum()), substituted
