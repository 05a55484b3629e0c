"""Static output feedback of a plan's linear control laws: U = G [y; ẏ].

A law that declares ``LINEAR`` (pd_consensus, pd_local, dvf, off) computes
U_i as a linear function of its own and its neighbours' sampled (y, ẏ)
(Eq. 23). Its gains are read off the law object itself, by evaluating
``compute`` on unit measurements, so the linear model closes exactly the
law the simulator runs; a random superposition check then confirms the law
is linear as declared. A law that is not linear is refused by name.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lss_core.control.base import ControlLaw, Measurement, position_of
from lss_core.control.registry import create_law
from lss_core.plan import Plan

#: Relative tolerance of the superposition check of a law declared linear.
LINEARITY_TOLERANCE = 1e-12


class NonlinearLawError(ValueError):
    """A law that cannot be written as static linear output feedback."""


def neighbours_of(i: int, n: int) -> list[int]:
    """0-based neighbours of substructure ``i`` in a chain of ``n``, in the order the laws see them."""
    return [j for j in (i - 1, i + 1) if 0 <= j < n]


def _evaluate(law: ControlLaw, i: int, n: int, y: np.ndarray, ydot: np.ndarray) -> float:
    own = Measurement(float(y[i]), float(ydot[i]))
    nbs = [Measurement(float(y[j]), float(ydot[j])) for j in neighbours_of(i, n)]
    return float(law.compute(own, nbs, position_of(i + 1, n)))


def plan_laws(plan: Plan, n: int) -> list[ControlLaw]:
    """The plan's law for each of the first ``n`` substructures (swaps are not applied)."""
    return [create_law(plan.controller.law, plan.controller.params) for _ in range(n)]


def output_feedback_gain(laws: Sequence[ControlLaw], rng_seed: int = 0) -> np.ndarray:
    """G, shape (n, 2 n), with U = G @ concatenate([y, ẏ]); y in m, ẏ in m/s, U in N.

    Columns 0..n-1 are the gains on y (N/m), n..2n-1 on ẏ (N s/m).
    Raises :class:`NonlinearLawError` naming the law if one is not declared
    linear, has an offset, or fails the superposition check.
    """
    n = len(laws)
    gain = np.zeros((n, 2 * n))
    rng = np.random.default_rng(rng_seed)
    for i, law in enumerate(laws):
        if not getattr(law, "LINEAR", False):
            raise NonlinearLawError(
                f"control law {law.name!r} (substructure {i + 1}) is not linear: only laws that declare LINEAR "
                "(pd_consensus, pd_local, dvf, off) can be closed in a linear model"
            )
        zero = np.zeros(n)
        offset = _evaluate(law, i, n, zero, zero)
        if offset != 0.0:
            raise NonlinearLawError(f"control law {law.name!r} (substructure {i + 1}) gives U = {offset!r} N at rest")
        for j in [i, *neighbours_of(i, n)]:
            unit = np.zeros(n)
            unit[j] = 1.0
            gain[i, j] = _evaluate(law, i, n, unit, zero)
            gain[i, n + j] = _evaluate(law, i, n, zero, unit)
        y, ydot = rng.standard_normal(n), rng.standard_normal(n)
        u = _evaluate(law, i, n, y, ydot)
        expected = gain[i] @ np.concatenate([y, ydot])
        scale = np.abs(gain[i]) @ np.abs(np.concatenate([y, ydot])) + 1e-300
        if abs(u - expected) > LINEARITY_TOLERANCE * scale:
            raise NonlinearLawError(
                f"control law {law.name!r} (substructure {i + 1}) declares LINEAR but is not: U = {u!r} N "
                f"where its unit responses give {expected!r} N"
            )
    return gain
