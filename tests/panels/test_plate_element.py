"""The ACM plate element and the panel type (docs/model.md section 8).

Expected values come from outside the code under test: Leissa's table for
the clamped-free-free-free square plate, closed-form strain energies of
fields the element must represent exactly, and the plate's mass ρ h a b.
"""

import numpy as np
import pytest
import scipy.linalg as la

from lss_core.dynamics.plate import build_plate_model, panel_spec

#: Leissa's frequency parameters ω a² √(ρh/D) of the CFFF square plate, ν = 0.3.
LEISSA_CFFF = np.array([3.492, 8.525, 21.43])
E, NU, RHO, H = 70e9, 0.3, 2700.0, 0.01
D = E * H**3 / (12.0 * (1.0 - NU**2))  # N·m, written out here, not taken from the code


def square_plate(n):
    return build_plate_model("square", panel_spec(1.0, 1.0, n, n, H, E, NU, RHO, 0.002, 0.0))


def cfff_parameters(model, count=3):
    """ω a² √(ρh/D) of the plate clamped along x = 0 (w, θx, θy of those nodes removed)."""
    xyz = np.asarray(model.node_xyz)
    clamped = np.flatnonzero(np.abs(xyz[:, 0]) < 1e-12)
    fixed = (3 * clamped[:, None] + np.arange(3)).ravel()
    keep = np.setdiff1d(np.arange(model.n_dof), fixed)
    k = model.stiffness.toarray()[np.ix_(keep, keep)]
    m = model.mass["consistent"].toarray()[np.ix_(keep, keep)]
    omega2 = la.eigh(k, m, eigvals_only=True, subset_by_index=[0, count - 1])
    return np.sqrt(omega2) * 1.0**2 * np.sqrt(RHO * H / D)


def nodal_field(xyz, w, w_x, w_y):
    """Nodal DOF (w, θx = ∂w/∂y, θy = -∂w/∂x) of a field given with its slopes."""
    x, y = xyz[:, 0], xyz[:, 1]
    return np.column_stack([w(x, y), w_y(x, y), -w_x(x, y)]).ravel()


def test_leissa_cfff_first_three_parameters_within_one_percent_on_a_20_by_20_mesh():
    lam = cfff_parameters(square_plate(20))
    assert np.all(np.abs(lam / LEISSA_CFFF - 1.0) < 0.01), lam
    # Converged finite-element values lie a few tenths of a percent below Leissa's (docs/model.md §8).
    assert np.all(lam < LEISSA_CFFF)


def test_mesh_convergence_towards_leissa():
    meshes = (4, 8, 16)
    lam = np.array([cfff_parameters(square_plate(n)) for n in meshes])
    steps = np.abs(np.diff(lam, axis=0))  # change from one refinement to the next, per mode
    assert np.all(steps[1:] < 0.5 * steps[:-1]), steps  # each halving of h at least halves the change
    assert np.all(np.abs(lam[-1] / LEISSA_CFFF - 1.0) < 0.01)
    assert np.all(np.abs(lam[-1] - lam[-2]) < 0.003 * LEISSA_CFFF)


@pytest.mark.parametrize(
    ("name", "w", "w_x", "w_y", "energy"),
    [
        # U = D/2 ∫ [(w_xx + w_yy)² - 2(1-ν)(w_xx w_yy - w_xy²)] dA over the 2 x 1 m panel
        ("bending x", lambda x, y: 0.5 * x**2, lambda x, y: x, lambda x, y: 0 * y, 0.5 * D * 2.0),
        ("bending y", lambda x, y: 0.5 * y**2, lambda x, y: 0 * x, lambda x, y: y, 0.5 * D * 2.0),
        ("twist", lambda x, y: x * y, lambda x, y: y, lambda x, y: x, D * (1.0 - NU) * 2.0),
        ("saddle", lambda x, y: 0.5 * (x**2 - y**2), lambda x, y: x, lambda x, y: -y, D * (1.0 - NU) * 2.0),
    ],
)
def test_constant_curvature_fields_have_their_exact_strain_energy(name, w, w_x, w_y, energy):
    """The patch test: the element holds every quadratic w exactly, with the DOF signs of section 8."""
    model = build_plate_model("panel", panel_spec())
    q = nodal_field(np.asarray(model.node_xyz), w, w_x, w_y)
    assert 0.5 * q @ (model.stiffness @ q) == pytest.approx(energy, rel=1e-10)


def test_rigid_motions_cost_no_energy_and_there_are_exactly_three():
    model = build_plate_model("panel", panel_spec(2.0, 1.0, 4, 2))
    xyz = np.asarray(model.node_xyz)
    k = model.stiffness.toarray()
    scale = np.abs(k).max()
    for w, w_x, w_y in [
        (lambda x, y: 1 + 0 * x, lambda x, y: 0 * x, lambda x, y: 0 * x),
        (lambda x, y: y, lambda x, y: 0 * x, lambda x, y: 1 + 0 * x),  # rotation about +x: θx = 1
        (lambda x, y: -x, lambda x, y: -1 + 0 * x, lambda x, y: 0 * x),  # rotation about +y: θy = 1
    ]:
        q = nodal_field(xyz, w, w_x, w_y)
        assert np.abs(k @ q).max() < 1e-10 * scale
    eig = np.linalg.eigvalsh(k)
    assert np.sum(np.abs(eig) < 1e-9 * eig.max()) == 3


def test_panel_2x1_mass_symmetry_and_frames():
    model = build_plate_model("panel_2x1", panel_spec())
    assert model.n_nodes == 45 and model.n_dof == 135 and model.elements.shape == (32, 4)
    translation = np.zeros(135)
    translation[0::3] = 1.0
    for kind in ("consistent", "lumped"):
        m = model.mass[kind]
        assert translation @ (m @ translation) == pytest.approx(RHO * H * 2.0 * 1.0, rel=1e-12)  # 54 kg
        assert abs(m - m.T).max() == 0.0
        assert np.linalg.eigvalsh(m.toarray()).min() > 0.0
    assert abs(model.stiffness - model.stiffness.T).max() <= 1e-12 * abs(model.stiffness).max()
    assert abs(model.damping - 0.002 * model.stiffness).max() == 0.0
    xyz = np.asarray(model.node_xyz)
    np.testing.assert_allclose(xyz[list(model.frames["root"])][:, :2], [[0.0, y] for y in np.linspace(0, 1, 5)])
    np.testing.assert_allclose(xyz[list(model.frames["tip"])][:, :2], [[2.0, y] for y in np.linspace(0, 1, 5)])
    assert model.frames["sensor"] == model.frames["actuator"]
    np.testing.assert_allclose(xyz[list(model.frames["sensor"])], [[1.0, 0.5, 0.0]])
    assert model.length == pytest.approx(2.02)
    assert model.z_component == 0  # w is the z displacement


def test_two_by_two_gauss_would_change_the_frequencies():
    """Why 5 x 5: the mass integrand is of degree 6 per direction; a 2-point rule is not exact."""
    from numpy.polynomial.legendre import leggauss

    g, wg = leggauss(2)
    g = 0.5 * (g + 1.0)
    exact = 1.0 / 7.0  # ∫0^1 ξ^6 dξ, the highest term of Nᵀ N
    assert abs((0.5 * wg * g**6).sum() - exact) > 1e-3
