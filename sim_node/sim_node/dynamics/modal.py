"""Natural frequencies of a stage, from MDMA or from TDMA.

MDMA: the constrained eigenproblem ``K φ = ω² M φ`` with ``Φ φ = 0``,
solved as the augmented pencil ``[[K, Φᵀ], [Φ, 0]] x = ω² [[M, 0], [0, 0]] x``
in shift-invert mode (ARPACK mode 3 accepts the semi-definite right-hand
matrix). TDMA: ``K φ = ω² M φ`` of the merged model. Large models are solved
with the shift σ = 0, where the lowest modes converge fastest; small ones
(≤ DENSE_LIMIT DOF) densely, MDMA on an orthonormal null-space basis of Φ.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import build_structure
from .substructure import SubstructureModel
from .tdma import build_tdma

#: Below this size the dense generalized eigensolver is used.
DENSE_LIMIT = 600


def _lowest(k, m, count: int) -> np.ndarray:
    """Lowest ``count`` eigenvalues ω² of the pencil (k, m) by shift-invert ARPACK, ascending."""
    vals = spla.eigsh(sp.csc_matrix(k), k=count, M=sp.csc_matrix(m), sigma=0.0, which="LM", tol=0.0, return_eigenvectors=False)
    return np.sort(vals)


def _lowest_dense(k, m, count: int, constraints=None) -> np.ndarray:
    """Dense symmetric solve; with constraints, on an orthonormal null-space basis of Φ."""
    k, m = k.toarray(), m.toarray()
    if constraints is not None:
        basis = la.null_space(constraints.toarray())
        k, m = basis.T @ k @ basis, basis.T @ m @ basis
    count = min(count, k.shape[0])
    return la.eigh(k, m, eigvals_only=True, subset_by_index=[0, count - 1])


def natural_frequencies(models: Sequence[SubstructureModel], count: int = 6, method: str = "mdma", mass: str = "consistent") -> np.ndarray:
    """Lowest ``count`` natural frequencies (Hz) of the stage made of ``models``."""
    if method == "mdma":
        st = build_structure(models, mass)
        phi = st.constraint_matrix()
        if st.n_dof <= DENSE_LIMIT:
            omega2 = _lowest_dense(st.stiffness_matrix(), st.mass_matrix(), count, phi)
            return np.sqrt(np.maximum(omega2, 0.0)) / (2.0 * np.pi)
        k = sp.bmat([[st.stiffness_matrix(), phi.T], [phi, None]], format="csc")
        m = sp.bmat([[st.mass_matrix(), None], [None, sp.csr_matrix((phi.shape[0], phi.shape[0]))]], format="csc")
        omega2 = _lowest(k, m, count)
    elif method == "tdma":
        model = build_tdma(models, mass)
        if model.n_dof <= DENSE_LIMIT:
            omega2 = _lowest_dense(model.stiffness, model.mass, count)
        else:
            omega2 = _lowest(model.stiffness, model.mass, count)
    else:
        raise ValueError(f"method {method!r} not one of ('mdma', 'tdma')")
    return np.sqrt(np.maximum(omega2, 0.0)) / (2.0 * np.pi)
