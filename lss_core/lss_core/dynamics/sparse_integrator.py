"""Generalized-α on global sparse matrices, with or without constraints.

Used for the TDMA baseline (no multipliers) and as a direct-factorisation
cross-check of the block MDMA integrator: the iteration matrix
``[[Ŝ, Φᵀ], [Φ, 0]]`` is assembled and LU-factored (SuperLU) once.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lss_core import defaults
from lss_core.dynamics.generalized_alpha import GeneralizedAlphaStepper


class SparseIntegrator(GeneralizedAlphaStepper):
    """Generalized-α for ``M q̈ + C q̇ + K q + Φᵀ λ = B f``, ``Φ q = 0``.

    Parameters
    ----------
    mass, damping, stiffness : sparse, shape (n, n)
        kg, N·s/m, N/m.
    input_matrix : sparse, shape (n, n_in)
        B: maps the input vector f (the ravelled ``forces`` array) to F.
    constraints : sparse, shape (m, n), optional
        Φ; None for an unconstrained model.
    h, rho_inf : step size (s) and spectral radius at infinity.
    """

    def __init__(
        self, mass, damping, stiffness, input_matrix, constraints=None, h=defaults.H, rho_inf=defaults.RHO_INF
    ):
        super().__init__(h, rho_inf)
        self.mass = sp.csr_matrix(mass)
        self.damping = sp.csr_matrix(damping)
        self.stiffness = sp.csr_matrix(stiffness)
        self.input_matrix = sp.csr_matrix(input_matrix)
        n = self.mass.shape[0]
        self.constraints = sp.csr_matrix((0, n)) if constraints is None else sp.csr_matrix(constraints)
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.a = np.zeros(n)
        self.lam = np.zeros(self.constraints.shape[0])
        self._factor()

    def _saddle(self, block):
        phi = self.constraints
        if phi.shape[0] == 0:
            return spla.splu(sp.csc_matrix(block))
        return spla.splu(sp.bmat([[block, phi.T], [phi, None]], format="csc"))

    def _factor(self) -> None:
        w_m, w_c, w_k = self.iteration_matrix_weights()
        self._step_lu = self._saddle(w_m * self.mass + w_c * self.damping + w_k * self.stiffness)
        self._accel_lu = self._saddle(self.mass)
        self._inv_beta_h2 = 1.0 / (self.params.beta * self.h * self.h)

    def _split(self, sol):
        n = self.mass.shape[0]
        return sol[:n], sol[n:]

    def _solve_step(self, q_hat, v_hat, forces):
        alpha_m, c_va, c_qv, c_qa = self.residual_weights()
        a, v, q = self.a, self.v, self.q
        r = (
            self.input_matrix @ np.ravel(forces)
            - self.mass @ (alpha_m * a)
            - self.damping @ (v + c_va * a)
            - self.stiffness @ (q + c_qv * v + c_qa * a)
        )
        g = -(self.constraints @ q_hat) * self._inv_beta_h2
        return self._split(self._step_lu.solve(np.concatenate([r, g])))

    def _consistent_acceleration(self, forces):
        r = self.input_matrix @ np.ravel(forces) - self.damping @ self.v - self.stiffness @ self.q
        g = np.zeros(self.constraints.shape[0])
        return self._split(self._accel_lu.solve(np.concatenate([r, g])))
