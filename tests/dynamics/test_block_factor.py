"""The incremental banded factor of the MDMA Schur complement (issue 9, item 1).

The reference here is independent of the incremental code: the Schur
complement G = Φ Ŝ⁻¹ Φᵀ assembled from the global sparse matrices (SuperLU
solve of the block-diagonal Ŝ) and factored densely by NumPy.
"""

import hashlib

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from lss_core.dynamics.assembly import MDMAStructure, build_structure
from lss_core.dynamics.mdma_integrator import MDMAIntegrator


def _grown(model, n, h=0.01, rho_inf=0.9):
    st = MDMAStructure()
    st.append(model)
    integ = MDMAIntegrator(st, h, rho_inf)
    for _ in range(n - 1):
        integ.append(model)
    return integ


def _dense_lower(factor) -> np.ndarray:
    """L from the LAPACK lower band storage: L[j + o, j] = band[o, j]."""
    band = factor.band
    n = band.shape[1]
    out = np.zeros((n, n))
    for o in range(band.shape[0]):
        j = np.arange(n - o)
        out[j + o, j] = band[o, : n - o]
    return out


def _schur_from_global_matrices(integ) -> np.ndarray:
    st = integ.structure
    w_m, w_c, w_k = integ.iteration_matrix_weights()
    s_hat = (w_m * st.mass_matrix() + w_c * st.damping_matrix() + w_k * st.stiffness_matrix()).tocsc()
    phi = st.constraint_matrix()
    x = spla.splu(s_hat).solve(phi.T.toarray())
    g = phi @ x
    return 0.5 * (g + g.T)


def _band_digest(factor, n_rows: int) -> str:
    """SHA-256 of the entries L[i, j], j <= i < n_rows (the first n_rows rows of L)."""
    band = factor.band
    h = hashlib.sha256()
    for o in range(band.shape[0]):
        h.update(np.ascontiguousarray(band[o, : max(n_rows - o, 0)]).tobytes())
    return h.hexdigest()


def test_factor_grown_by_appends_equals_a_dense_factor_from_scratch_at_n50(truss_bay13):
    n = 50
    integ = _grown(truss_bay13, n)
    l_inc = _dense_lower(integ.step_factor)
    l_ref = np.linalg.cholesky(_schur_from_global_matrices(integ))
    assert l_inc.shape == (12 * n, 12 * n)
    assert np.abs(l_inc - l_ref).max() < 1e-10 * np.abs(l_ref).max()
    # Built at once (MDMAIntegrator on the whole structure) the factor is the same, bit for bit.
    at_once = MDMAIntegrator(build_structure([truss_bay13] * n), 0.01, 0.9)
    assert np.array_equal(at_once.step_factor.band, integ.step_factor.band)
    assert np.array_equal(at_once.accel_factor.band, integ.accel_factor.band)


def test_consistent_acceleration_factor_equals_a_dense_factor(truss_bay13):
    integ = _grown(truss_bay13, 7)
    st = integ.structure
    phi = st.constraint_matrix()
    g = phi @ spla.splu(st.mass_matrix().tocsc()).solve(phi.T.toarray())
    l_ref = np.linalg.cholesky(0.5 * (g + g.T))
    assert np.abs(_dense_lower(integ.accel_factor) - l_ref).max() < 1e-10 * np.abs(l_ref).max()


def test_append_leaves_every_existing_factor_row_and_type_operator_untouched(truss_bay13):
    integ = _grown(truss_bay13, 5)
    factors = (integ.step_factor, integ.accel_factor)
    before = [(list(f.diag_blocks), list(f.off_blocks), _band_digest(f, 60), dict(f.type_ops)) for f in factors]
    ops_before = [f.type_ops[id(truss_bay13)].a_inv for f in factors]
    for _ in range(40):  # past a doubling of the band's capacity
        integ.append(truss_bay13)
    for f, (diag, off, digest, ops), a_inv in zip(factors, before, ops_before):
        assert all(a is b for a, b in zip(f.diag_blocks[:5], diag))
        assert all(a is b for a, b in zip(f.off_blocks[:5], off))
        assert all(not blk.flags.writeable for blk in f.diag_blocks)
        assert _band_digest(f, 60) == digest
        # One set of operators for the one type, never rebuilt: Ŝ⁻¹, W and the folded operators.
        assert list(f.type_ops) == list(ops) and f.type_ops[id(truss_bay13)].a_inv is a_inv
        assert f.type_ops[id(truss_bay13)].w.shape == (truss_bay13.n_dof, 24)
        assert len(f.diag_blocks) == 45 and f.band.shape == (24, 12 * 45)


def test_changing_h_or_rho_inf_refactors_once_and_matches_a_fresh_integrator(truss_bay13):
    integ = _grown(truss_bay13, 4)
    integ.set_step(h=0.005, rho_inf=0.7)
    fresh = MDMAIntegrator(build_structure([truss_bay13] * 4), 0.005, 0.7)
    assert np.array_equal(integ.step_factor.band, fresh.step_factor.band)
    f = np.tile([-0.1, 0.3], (4, 1))
    integ.initialize(f)
    fresh.initialize(f)
    for _ in range(20):
        integ.step(f)
        fresh.step(f)
    assert np.array_equal(integ.q, fresh.q)


def test_mixed_types_use_one_group_each_and_match_a_direct_solve(truss_bay13):
    from dataclasses import replace

    from lss_core.dynamics.sparse_integrator import SparseIntegrator

    stiff = replace(
        truss_bay13,
        stiffness=(2.0 * truss_bay13.stiffness).tocsr(),
        damping=(2.0 * truss_bay13.damping).tocsr(),
        content_hash="stiff",
    )
    models = [truss_bay13, stiff, truss_bay13, stiff, stiff]
    st = build_structure(models)
    fast = MDMAIntegrator(st, 0.01, 0.9)
    assert len(fast.layout.groups) == 2 and fast.layout.groups[0].sl is None
    b = sp.hstack([st.frame_force_matrix("actuator"), st.frame_force_matrix("tip")]).tocsr()
    order = np.arange(2 * len(models)).reshape(2, -1).T.ravel()
    direct = SparseIntegrator(
        st.mass_matrix(), st.damping_matrix(), st.stiffness_matrix(), b[:, order], st.constraint_matrix(), 0.01, 0.9
    )
    f = np.tile([-0.2, 0.5], (len(models), 1))
    fast.initialize(f)
    direct.initialize(f)
    for _ in range(200):
        fast.step(f)
        direct.step(f)
    assert np.abs(fast.q - direct.q).max() < 1e-9 * np.abs(direct.q).max()


def test_constraint_residuals_at_round_off_at_n1000(truss_bay13):
    n = 1000
    integ = MDMAIntegrator(build_structure([truss_bay13] * n), 0.01, 0.9)
    f = np.zeros((n, 2))
    f[-1, 1] = 2.0
    integ.initialize(f)
    for _ in range(5):
        integ.step(f)
    rq, rv = integ.constraint_residuals()
    assert np.abs(integ.q).max() > 0
    assert rq < 1e-13 * np.abs(integ.q).max() and rv < 1e-11 * np.abs(integ.v).max()
