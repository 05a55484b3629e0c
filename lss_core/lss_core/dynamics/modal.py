"""Natural frequencies of a stage, from MDMA or from TDMA.

MDMA: the constrained eigenproblem ``K φ = ω² M φ`` with ``Φ φ = 0``, by
the null-space method: ``φ = T ψ`` with the sparse basis T of Φ's null
space (slave elimination of the constrained interface DOF), then
``Tᵀ K T ψ = ω² Tᵀ M T ψ`` (M, K the block-diagonal MDMA matrices).
TDMA: ``K φ = ω² M φ`` of the merged model. Large pencils are solved in
shift-invert mode with σ = 0, where the lowest modes converge fastest;
small ones (≤ DENSE_LIMIT DOF) densely.
Each eigenvalue is then refined as a Rayleigh quotient (see
:func:`natural_frequencies`).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lss_core import defaults
from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.substructure import SubstructureModel
from lss_core.dynamics.tdma import build_tdma
from lss_core.elements.registry import element_kind

#: Below this size the dense generalized eigensolver is used.
DENSE_LIMIT = 600


#: Shift of the shift-invert solve, rad²/s². The pencil is positive definite (the first
#: root frame is fixed), so σ = 0 is admissible and is the nearest point to the lowest
#: modes. Any positive σ near ω1² would not help: at N = 1000 ω1² ≈ 3e-10 rad²/s² lies
#: below the precision of the factor of K itself (ε ‖K‖ / m ≈ 1e-9), so the factorisation
#: cannot tell it from 0; what resolves ω1 is the Rayleigh quotient below.
SHIFT = 0.0
#: ARPACK's relative tolerance on the eigenvalues 1/(ω² - σ) of the inverted operator. Tighter
#: than what the factor of K delivers for soft modes, on purpose: the eigenvectors must be
#: as good as the factor allows, since the Rayleigh quotient's error is their error squared.
TOLERANCE = 1e-12


def _lowest(k, m, count: int):
    """Lowest ``count`` eigenpairs of the pencil (k, m) by shift-invert ARPACK, ascending.

    The start vector is fixed, so results are reproducible.
    """
    v0 = np.linspace(1.0, 2.0, k.shape[0])
    vals, vecs = spla.eigsh(
        sp.csc_matrix(k), k=count, M=sp.csc_matrix(m), sigma=SHIFT, which="LM", tol=TOLERANCE, v0=v0
    )
    order = np.argsort(vals)
    return vals[order], vecs[:, order]


def _lowest_dense(k, m, count: int, constraints=None):
    """Dense symmetric solve; with constraints, on an orthonormal null-space basis of Φ."""
    k, m = k.toarray(), m.toarray()
    basis = None
    if constraints is not None:
        basis = la.null_space(constraints.toarray())
        k, m = basis.T @ k @ basis, basis.T @ m @ basis
    count = min(count, k.shape[0])
    vals, vecs = la.eigh(k, m, subset_by_index=[0, count - 1])
    return vals, (vecs if basis is None else basis @ vecs)


def rod_strain_energy_x2(node_xyz, rods, axial_stiffness, u) -> np.ndarray:
    """Twice the strain energy Σ (EA/L) (e·(u_b - u_a))² of rods, per mode.

    node_xyz (n_nodes, 3) m; rods (n_rods, 2); axial_stiffness EA (N, scalar
    or (n_rods,)); u (3 n_nodes, n_modes). A sum of non-negative terms: free
    of the cancellation of φᵀ K φ for smooth, low modes.
    """
    d = node_xyz[rods[:, 1]] - node_xyz[rods[:, 0]]
    length = np.linalg.norm(d, axis=1)
    e = d / length[:, None]
    u = u.reshape(node_xyz.shape[0], 3, -1)
    stretch = np.einsum("rk,rkm->rm", e, u[rods[:, 1]] - u[rods[:, 0]])
    return ((axial_stiffness / length)[:, None] * stretch**2).sum(axis=0)


def _refined_mdma(models, st, vecs) -> np.ndarray:
    """Rayleigh quotients 2U / (φᵀ M φ) of MDMA modes, U summed element by element (rod by rod).

    Blocks of one type are evaluated together: the modes' displacements of
    all of them as one (n_blocks, d, n_modes) array (no loop over blocks).
    """
    phi = vecs[: st.n_dof]
    twice_u = np.zeros(phi.shape[1])
    by_model: dict[int, list] = {}
    for blk in st.blocks:
        by_model.setdefault(id(blk.model), []).append(blk)
    for blocks in by_model.values():
        model = blocks[0].model
        idx = np.array([b.dof_offset for b in blocks])[:, None] + np.arange(model.n_dof)
        u = phi[idx]  # (n_blocks, d, n_modes)
        u = np.moveaxis(u, 0, 1).reshape(model.n_dof, -1)  # each block's modes side by side
        per = element_kind(model.kind).strain_energy_x2(model, model.node_xyz, None, u)
        twice_u += per.reshape(len(blocks), -1).sum(axis=0)
    return twice_u / np.einsum("im,im->m", phi, st.mass_matrix() @ phi)


def _refined_tdma(model, vecs) -> np.ndarray:
    """Rayleigh quotients of TDMA modes, U summed element by element over all substructures."""
    full = np.zeros((3 * model.node_xyz.shape[0], vecs.shape[1]))
    full[model.free_dofs] = vecs
    twice_u = np.zeros(vecs.shape[1])
    for sub, local in zip(model.models, model.node_map):
        twice_u += element_kind(sub.kind).strain_energy_x2(sub, model.node_xyz, local, full)
    return twice_u / np.einsum("im,im->m", vecs, model.mass @ vecs)


def _energy_by_elements(models) -> bool:
    """Every substructure's kind sums its strain energy element by element (trusses: rod by rod).

    Only then is each ω² refined as a Rayleigh quotient; other stages (plates) are solved as they are.
    """
    return all(element_kind(m.kind).has_strain_energy(m) for m in models)


def natural_frequencies(
    models: Sequence[SubstructureModel],
    count: int = 6,
    method: str = defaults.METHOD,
    mass: str = defaults.MASS,
    refine: bool = True,
    check: dict | None = None,
) -> np.ndarray:
    """Lowest ``count`` natural frequencies (Hz) of the stage made of ``models``, ascending.

    With ``refine`` (rod models), each ω² is the Rayleigh quotient of its
    mode with the strain energy summed rod by rod: the eigensolvers' round-off
    on the soft, long structure (~1e-8 relative at 18 stages, from products
    with the assembled K) drops to ~1e-12. At 1000 stages the eigensolver's
    own ω1² is ~13 % off (its operator is K⁻¹, conditioned ~1e19), while the
    Rayleigh quotient of its mode follows the Euler-Bernoulli 1/L² law to
    ~1e-5: the mode is good to ~sqrt of that, and the quotient's error is
    the square of the mode's.

    ``check``, if given, receives ``solver_hz`` (the eigensolver's values,
    same order) and ``max_rel_gap`` = max |f_solver - f| / f.
    """
    if method == "mdma":
        st = build_structure(models, mass)
        basis = st.constraint_null_space()
        k = (basis.T @ st.stiffness_matrix() @ basis).tocsr()
        m = (basis.T @ st.mass_matrix() @ basis).tocsr()
        solve = _lowest_dense if k.shape[0] <= DENSE_LIMIT else _lowest
        omega2, vecs = solve(k, m, count)
        vecs = basis @ vecs
        solver = omega2
        if refine and _energy_by_elements(models):
            omega2 = _refined_mdma(models, st, vecs)
    elif method == "tdma":
        model = build_tdma(models, mass)
        solve = _lowest_dense if model.n_dof <= DENSE_LIMIT else _lowest
        omega2, vecs = solve(model.stiffness, model.mass, count)
        solver = omega2
        if refine and _energy_by_elements(models):
            omega2 = _refined_tdma(model, vecs)
    else:
        raise ValueError(f"method {method!r} not one of ('mdma', 'tdma')")
    hz = np.sqrt(np.maximum(omega2, 0.0)) / (2.0 * np.pi)
    order = np.argsort(hz)
    if check is not None:
        solver_hz = (np.sqrt(np.maximum(solver, 0.0)) / (2.0 * np.pi))[order]
        check["solver_hz"] = solver_hz
        check["max_rel_gap"] = float(np.max(np.abs(solver_hz - hz[order]) / hz[order]))
    return hz[order]
