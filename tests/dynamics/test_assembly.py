"""MDMA assembly (docs/model.md sections 1 and 3)."""

import hashlib

import numpy as np
import scipy.sparse as sp

from lss_core.dynamics.assembly import MDMAStructure


def _digest(mat):
    return hashlib.sha256(mat.data.tobytes() + mat.indices.tobytes() + mat.indptr.tobytes()).hexdigest()


def test_appending_a_stage_leaves_existing_blocks_untouched(truss_bay13):
    st = MDMAStructure()
    st.append(truss_bay13)
    st.append(truss_bay13)
    blocks_before = list(st.blocks)
    constraint_blocks_before = list(st.constraints.blocks)
    digests = [_digest(b.model.stiffness) for b in st.blocks]
    phi_before = st.constraint_matrix().toarray()
    st.append(truss_bay13)
    # The same block objects, referencing the type's one matrix object (no copy).
    assert all(a is b for a, b in zip(st.blocks, blocks_before))
    assert all(b.model.stiffness is truss_bay13.stiffness for b in st.blocks)
    assert all(a is b for a, b in zip(st.constraints.blocks, constraint_blocks_before))
    assert [_digest(b.model.stiffness) for b in st.blocks[:2]] == digests
    # Φ grows by appending rows and columns: the old part is unchanged, the new column block is zero in old rows.
    phi = st.constraint_matrix().toarray()
    assert np.array_equal(phi[: phi_before.shape[0], : phi_before.shape[1]], phi_before)
    assert not phi[: phi_before.shape[0], phi_before.shape[1] :].any()
    for blk in st.constraints.blocks:
        assert not blk.dofs.flags.writeable


def test_stage_n_has_168n_dof_and_12n_multipliers(truss_bay13):
    st = MDMAStructure()
    for n in range(1, 7):
        st.append(truss_bay13)
        assert st.n_dof == 168 * n
        assert st.n_multipliers == 12 * n
        phi = st.constraint_matrix()
        assert sp.issparse(phi) and phi.shape == (12 * n, 168 * n)
        assert phi.nnz == 12 + 24 * (n - 1)


def test_constraints_tie_tip_to_next_root_and_fix_the_first_root(truss_bay13):
    st = MDMAStructure()
    for _ in range(3):
        st.append(truss_bay13)
    phi = st.constraint_matrix()
    xyz = st.global_node_xyz()
    # A rigid translation of the whole structure violates only the boundary rows.
    t = np.tile([0.1, -0.2, 0.3], st.n_dof // 3)
    r = phi @ t
    assert np.allclose(r[:12], np.tile([0.1, -0.2, 0.3], 4)) and np.allclose(r[12:], 0.0)
    # Connected nodes coincide in space.
    for blk in st.constraints.blocks[1:]:
        nodes = blk.dofs // 3
        assert np.allclose(xyz[nodes[:, 0]], xyz[nodes[:, 1]])


def test_global_matrices_are_block_diagonal_and_symmetric(truss_bay13):
    st = MDMAStructure()
    for _ in range(3):
        st.append(truss_bay13)
    for mat in (st.mass_matrix(), st.stiffness_matrix(), st.damping_matrix()):
        assert abs(mat - mat.T).max() == 0.0
        dense = mat.toarray()
        assert not dense[:168, 168:].any()
    assert np.array_equal(st.stiffness_matrix()[168:336, 168:336].toarray(), truss_bay13.stiffness.toarray())


def test_null_space_basis_spans_the_constrained_motions(truss_bay13):
    st = MDMAStructure()
    for _ in range(3):
        st.append(truss_bay13)
    t = st.constraint_null_space()
    phi = st.constraint_matrix()
    assert t.shape == (st.n_dof, st.n_dof - st.n_multipliers)
    assert abs(phi @ t).max() == 0.0
    assert np.linalg.matrix_rank(t.toarray()) == t.shape[1]
