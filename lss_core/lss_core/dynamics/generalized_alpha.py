"""Generalized-α for the linear index-3 DAE of Eq. 12 (docs/model.md section 5).

Balance at the intermediate time with the Chung-Hulbert weights::

    M [(1-αm) a' + αm a] + C [(1-αf) v' + αf v] + K [(1-αf) q' + αf q]
        + Φᵀ [(1-αf) λ' + αf λ] = F_k,          Φ q' = 0,

Newmark updates ``q' = q̂ + β h² a'``, ``v' = v̂ + γ h a'`` with the
predictors ``q̂ = q + h v + h² (½-β) a`` and ``v̂ = v + h (1-γ) a``.
Newton-Raphson on [q'; λ'] with the increment of q' written as β h² Δa'
gives the iteration matrix::

    [[Ŝ, Φᵀ], [Φ, 0]],   Ŝ = (1-αm) M + (1-αf) γ h C + (1-αf) β h² K,

i.e. the constraint rows scaled by 1/(β h²), so it stays well conditioned as
h shrinks. The model is linear: the matrix is constant for a stage and step
size, factored once, and the Newton iteration started from the predictor
converges in exactly one solve. The force F_k is the zero-order-held force
of the whole step (docs/model.md section 6).

:class:`GeneralizedAlphaStepper` holds the bookkeeping (time, step counter,
state, parameters); a subclass provides the linear algebra:

``_factor()``
    factor the iteration matrix for the current model and step size;
``_solve_step(q_hat, v_hat, forces)``
    return ``(a_new, lam_alpha)`` solving the balance and constraint;
``_consistent_acceleration(forces)``
    return ``(a, lam)`` with ``M a + Φᵀ λ = F - C v - K q`` and ``Φ a = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lss_core import defaults


@dataclass(frozen=True)
class GeneralizedAlphaParameters:
    """Chung-Hulbert parameters from the spectral radius at infinity ρ∞ ∈ [0, 1]."""

    rho_inf: float
    alpha_m: float
    alpha_f: float
    gamma: float
    beta: float

    @classmethod
    def from_rho_inf(cls, rho_inf: float) -> GeneralizedAlphaParameters:
        rho = float(rho_inf)
        if not (0.0 <= rho <= 1.0) or not math.isfinite(rho):
            raise ValueError(f"rho_inf = {rho_inf!r}: must be in [0, 1]")
        alpha_m = (2.0 * rho - 1.0) / (rho + 1.0)
        alpha_f = rho / (rho + 1.0)
        gamma = 0.5 - alpha_m + alpha_f
        beta = 0.25 * (1.0 - alpha_m + alpha_f) ** 2
        return cls(rho, alpha_m, alpha_f, gamma, beta)


class GeneralizedAlphaStepper:
    """Bookkeeping of a generalized-α integration (in the manner of scipy's OdeSolver).

    Attributes
    ----------
    h : float
        Step size, s.
    params : GeneralizedAlphaParameters
    step_index : int
        k; the current time is ``t = k h`` (computed, never accumulated).
    q, v, a : ndarray, shape (n_dof,)
        Displacement (m), velocity (m/s), acceleration (m/s²) at ``t``.
    lam : ndarray, shape (n_multipliers,)
        Lagrange multipliers λ at ``t``, N.
    """

    def __init__(self, h: float, rho_inf: float = defaults.RHO_INF, t0_index: int = 0) -> None:
        if not (h > 0.0 and math.isfinite(h)):
            raise ValueError(f"h = {h!r}: the step size must be a positive number of seconds")
        self.h = float(h)
        self.params = GeneralizedAlphaParameters.from_rho_inf(rho_inf)
        self.step_index = int(t0_index)
        self.q = np.zeros(0)
        self.v = np.zeros(0)
        self.a = np.zeros(0)
        self.lam = np.zeros(0)

    @property
    def t(self) -> float:
        return self.step_index * self.h

    # -- public API -------------------------------------------------------------
    def initialize(self, forces) -> None:
        """Consistent accelerations and multipliers for the current q, v and forces."""
        self.a, self.lam = self._consistent_acceleration(forces)

    def step(self, forces) -> None:
        """Advance one step with the zero-order-held ``forces`` of this step."""
        p, h = self.params, self.h
        q, v, a = self.q, self.v, self.a
        q_hat = q + h * v + (h * h * (0.5 - p.beta)) * a
        v_hat = v + (h * (1.0 - p.gamma)) * a
        a_new, lam_alpha = self._solve_step(q_hat, v_hat, forces)
        self.q = q_hat + (p.beta * h * h) * a_new
        self.v = v_hat + (p.gamma * h) * a_new
        self.a = a_new
        self.lam = (lam_alpha - p.alpha_f * self.lam) / (1.0 - p.alpha_f)
        self.step_index += 1

    def iteration_matrix_weights(self):
        """Weights (w_M, w_C, w_K) of Ŝ = w_M M + w_C C + w_K K."""
        p, h = self.params, self.h
        return (1.0 - p.alpha_m, (1.0 - p.alpha_f) * p.gamma * h, (1.0 - p.alpha_f) * p.beta * h * h)

    def residual_weights(self):
        """Coefficients of the known part of the balance, see ``_solve_step``.

        With ``x = [a, v, q]`` at t_k the right-hand side is
        ``F - M (αm a) - C (v + c_va a) - K (q + c_qv v + c_qa a)``.
        Returns ``(alpha_m, c_va, c_qv, c_qa)``.
        """
        p, h = self.params, self.h
        c_va = (1.0 - p.alpha_f) * h * (1.0 - p.gamma)
        c_qv = (1.0 - p.alpha_f) * h
        c_qa = (1.0 - p.alpha_f) * h * h * (0.5 - p.beta)
        return p.alpha_m, c_va, c_qv, c_qa

    # -- to be provided by subclasses ------------------------------------------
    def _factor(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def _solve_step(self, q_hat, v_hat, forces):  # pragma: no cover - interface
        raise NotImplementedError

    def _consistent_acceleration(self, forces):  # pragma: no cover - interface
        raise NotImplementedError
