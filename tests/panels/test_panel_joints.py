"""Φ rows of the panel joints: Eq. 1 between panels, Eq. 4 at the root, the truss-to-panel fit (section 8)."""

import numpy as np
import pytest

from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.joints import joint_matrix
from lss_core.dynamics.rigid_attach import fit_rigid_motion, rigid_fit_matrix

L_C = 0.02  # m, the gap of panel_2x1


def test_clamped_root_is_w_thetax_thetay_zero_at_the_five_root_nodes(panel_2x1):
    st = build_structure([panel_2x1])
    phi = st.constraint_matrix().toarray()
    assert phi.shape == (15, 135)
    # Root nodes 0..4 (x = 0), DOF 3 n + {0, 1, 2}: one unit entry per row.
    expected = np.zeros((15, 135))
    expected[np.arange(15), np.arange(15)] = 1.0
    np.testing.assert_array_equal(phi, expected)


def test_eq1_rows_between_two_panels_by_hand(panel_2x1):
    st = build_structure([panel_2x1, panel_2x1])
    phi = st.constraint_matrix().toarray()
    assert phi.shape == (30, 270)
    joint = phi[15:]
    for j in range(5):  # node pair (tip node 40 + j of panel 1, root node j of panel 2), same y
        tip, root = 3 * (40 + j), 135 + 3 * j
        w_row, tx_row, ty_row = joint[3 * j], joint[3 * j + 1], joint[3 * j + 2]
        # w_j - l_c θy_j - w_k = 0
        assert w_row[tip] == 1.0 and w_row[tip + 2] == pytest.approx(-L_C) and w_row[root] == -1.0
        assert np.count_nonzero(w_row) == 3
        assert tx_row[tip + 1] == 1.0 and tx_row[root + 1] == -1.0 and np.count_nonzero(tx_row) == 2
        assert ty_row[tip + 2] == 1.0 and ty_row[root + 2] == -1.0 and np.count_nonzero(ty_row) == 2
    # Panel 2 starts l_c after panel 1's tip (section 8 placement).
    assert st.blocks[1].x_offset == pytest.approx(2.0 + L_C)


def test_a_rigid_rotation_across_the_gap_satisfies_eq1(panel_2x1):
    """Two panels in one rigid rotation about y (w = -θ x, θy = θ) have Φ q = 0; a kink does not."""
    st = build_structure([panel_2x1, panel_2x1])
    xyz = st.global_node_xyz()
    theta = 1e-3
    q = np.zeros(st.n_dof)
    q[0::3], q[2::3] = -theta * xyz[:, 0], theta
    phi = st.constraint_matrix()
    assert np.abs((phi @ q)[15:]).max() < 1e-15
    q[135 + 2 :: 3] *= 2.0  # panel 2 rotated twice as much: the joint is violated
    assert np.abs((phi @ q)[15:]).max() > 1e-4


def test_rigid_fit_matrix_is_the_least_squares_fit_of_the_rigid_attachment():
    rng = np.random.default_rng(3)
    xyz = rng.normal(size=(4, 3))
    u = rng.normal(size=12)
    centre, t, theta = fit_rigid_motion(xyz, u)
    c2, fit = rigid_fit_matrix(xyz)
    np.testing.assert_allclose(c2, centre)
    np.testing.assert_allclose(fit @ u, np.concatenate([t, theta]), atol=1e-12)


def test_truss_to_panel_joint_carries_a_rigid_motion_of_the_frame(truss_bay13, panel_2x1):
    st = build_structure([truss_bay13, panel_2x1])
    truss, panel = st.blocks
    rng = np.random.default_rng(7)
    t, theta = rng.normal(size=3) * 1e-3, rng.normal(size=3) * 1e-3
    frame_xyz = truss.global_node_xyz()[list(truss_bay13.frames["tip"])]
    centre = frame_xyz.mean(axis=0)
    u_frame = t + np.cross(theta, frame_xyz - centre)
    j = joint_matrix(truss_bay13, truss.global_node_xyz(), panel_2x1, panel.global_node_xyz())
    root_xyz = panel.global_node_xyz()[list(panel_2x1.frames["root"])]
    r = root_xyz - centre
    # By hand: u_z = t_z + θx r_y - θy r_x, θx and θy are the frame's rotations.
    expected = np.column_stack(
        [t[2] + theta[0] * r[:, 1] - theta[1] * r[:, 0], np.full(5, theta[0]), np.full(5, theta[1])]
    )
    np.testing.assert_allclose(j @ u_frame.ravel(), expected.ravel(), atol=1e-15)
    # The rows of Φ are J q_tip - q_root.
    q = np.zeros(st.n_dof)
    q[truss.global_frame_dofs("tip").ravel()] = u_frame.ravel()
    q[panel.global_frame_dofs("root").ravel()] = expected.ravel()
    assert np.abs((st.constraint_matrix() @ q)[12:]).max() < 1e-16


def test_a_truss_cannot_follow_a_panel(truss_bay13, panel_2x1):
    with pytest.raises(ValueError, match="truss cannot be attached to a panel"):
        build_structure([panel_2x1, truss_bay13])
