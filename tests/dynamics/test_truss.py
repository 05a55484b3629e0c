"""The truss_bay13 substructure of docs/model.md section 2."""

import numpy as np

from lss_core.dynamics.truss import rigid_body_mode_count


def test_free_substructure_has_six_rigid_body_modes(truss_bay13):
    assert rigid_body_mode_count(truss_bay13.stiffness) == 6


def test_mass_is_81_5419_kg_with_both_mass_matrices(truss_bay13):
    # Reference value from an independent finite-element code (TOOLCHAIN.md).
    for kind in ("consistent", "lumped"):
        m = truss_bay13.mass_matrix(kind)
        x = np.zeros(truss_bay13.n_dof)
        x[0::3] = 1.0  # rigid translation in x
        assert abs(x @ (m @ x) - 81.5419) < 1e-4


def test_counts_follow_the_bay_pattern(truss_bay13):
    assert truss_bay13.n_nodes == 56 and truss_bay13.n_dof == 168
    assert truss_bay13.rods.shape == (174, 2)
    lengths = np.linalg.norm(
        truss_bay13.node_xyz[truss_bay13.rods[:, 1]] - truss_bay13.node_xyz[truss_bay13.rods[:, 0]], axis=1
    )
    assert np.sum(np.isclose(lengths, 1.5)) == 52 + 56
    assert np.sum(np.isclose(lengths, 1.5 * np.sqrt(2))) == 52 + 14


def test_mass_and_stiffness_are_symmetric_and_damping_is_beta_k(truss_bay13):
    k = truss_bay13.stiffness
    assert abs(k - k.T).max() == 0.0
    for kind in ("consistent", "lumped"):
        m = truss_bay13.mass_matrix(kind)
        assert abs(m - m.T).max() == 0.0
        assert np.all(np.linalg.eigvalsh(m.toarray()) > 0)
    assert abs(truss_bay13.damping - 0.002 * k).max() <= 1e-12 * abs(k).max()


def test_frames_are_at_the_documented_positions(truss_bay13):
    xyz = truss_bay13.node_xyz
    for frame, x in (("root", 0.0), ("tip", 19.5), ("sensor", 10.5), ("actuator", 10.5)):
        nodes = list(truss_bay13.frames[frame])
        assert len(nodes) == 4 and np.allclose(xyz[nodes, 0], x)
    assert np.allclose(
        xyz[list(truss_bay13.frames["root"]), 1:], [(-0.75, -0.75), (0.75, -0.75), (0.75, 0.75), (-0.75, 0.75)]
    )
