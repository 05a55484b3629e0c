"""Panels in the integrators and the modal analysis: MDMA against TDMA, growth, factor, frequencies.

MDMA (blocks and multipliers, the incremental block factor) and TDMA
(panel roots eliminated, one sparse model rebuilt per stage) share no
solver code, so their agreement to round-off checks the joints' handling;
the physics is checked against beam theory and invariants.
"""

import numpy as np
import pytest
import scipy.linalg as la
import scipy.sparse.linalg as spla

from lss_core.dynamics.assembly import MDMAStructure, build_structure
from lss_core.dynamics.mdma_integrator import MDMAIntegrator
from lss_core.dynamics.modal import natural_frequencies
from lss_core.dynamics.simulation import StructureSimulator

E, NU, RHO, H = 70e9, 0.3, 2700.0, 0.01


def run(models, method, steps=300, grow_every=None):
    """Outputs (steps, 4N) of a closed-loop-like run: W = 2 N on the newest tip, a force -0.5 i on actuator i."""
    first, rest = models[0], list(models[1:])
    sim = StructureSimulator(first, 0.01, 0.9, "consistent", method)
    if grow_every is None:
        for m in rest:
            sim.append(m)
        rest = []
    n_all = len(models)
    rows, residual = [], 0.0
    for k in range(steps):
        if rest and k > 0 and k % grow_every == 0:
            sim.append(rest.pop(0))
        n = sim.n_present
        f = np.zeros((n, 2))
        f[-1, 1] = 2.0
        f[:, 0] = -0.5 * np.arange(1, n + 1)
        sim.step(f)
        out = sim.outputs()
        pad = np.full(n_all - n, np.nan)
        rows.append(np.concatenate([out.y, pad, out.ydot, pad, out.tip_z, pad, out.tip_zdot, pad]))
        residual = max(residual, sim.constraint_residuals()[0])
    return np.array(rows), residual


@pytest.mark.parametrize("grow_every", [None, 60])
def test_mdma_equals_tdma_for_a_wing_of_five_panels(panel_2x1, grow_every):
    mdma, res = run([panel_2x1] * 5, "mdma", grow_every=grow_every)
    tdma, _ = run([panel_2x1] * 5, "tdma", grow_every=grow_every)
    peak = np.nanmax(np.abs(mdma))
    assert peak > 1e-3
    np.testing.assert_allclose(mdma, tdma, rtol=0, atol=1e-9 * peak)
    assert res < 1e-13 * peak


@pytest.mark.parametrize("grow_every", [None, 50])
def test_mdma_equals_tdma_for_a_truss_spine_with_a_panel_wing(truss_bay13, panel_2x1, grow_every):
    models = [truss_bay13, truss_bay13, panel_2x1, panel_2x1, panel_2x1]
    mdma, res = run(models, "mdma", grow_every=grow_every)
    tdma, _ = run(models, "tdma", grow_every=grow_every)
    peak = np.nanmax(np.abs(mdma))
    np.testing.assert_allclose(mdma, tdma, rtol=0, atol=1e-9 * peak)
    assert res < 1e-13 * peak


def test_attaching_a_panel_mid_run_does_not_jump(panel_2x1):
    sim = StructureSimulator(panel_2x1, 0.01, 0.9)
    f = np.array([[0.0, 2.0]])
    for _ in range(80):
        sim.step(f)
    before = sim.outputs()
    q_old = sim.integrator.q.copy()
    sim.append(panel_2x1)
    assert np.array_equal(sim.integrator.q[:135], q_old)  # the existing state untouched
    after = sim.outputs()
    assert after.y[0] == before.y[0] and after.tip_z[0] == before.tip_z[0]
    assert sim.constraint_residuals()[0] < 1e-15 and sim.constraint_residuals()[1] < 1e-13
    # The new panel moves with the tip as a rigid body: w = w_tip - θy (x - x_tip) at its tip edge.
    q = sim.integrator.q
    tip = np.arange(40, 45)
    slope = q[3 * tip + 2].mean()
    assert after.tip_z[1] == pytest.approx(before.tip_z[0] - slope * (2.0 + 0.02), rel=1e-6)


def test_factor_grown_panel_by_panel_equals_the_schur_complement_from_global_matrices(truss_bay13, panel_2x1):
    st = MDMAStructure()
    st.append(truss_bay13)
    integ = MDMAIntegrator(st, 0.01, 0.9)
    for m in [panel_2x1] * 4:
        old_blocks = list(integ.step_factor.diag_blocks)
        integ.append(m)
        # Constant-time append: the earlier block rows of L are the same objects.
        assert all(a is b for a, b in zip(integ.step_factor.diag_blocks, old_blocks))
    w_m, w_c, w_k = integ.iteration_matrix_weights()
    s_hat = (w_m * st.mass_matrix() + w_c * st.damping_matrix() + w_k * st.stiffness_matrix()).tocsc()
    phi = st.constraint_matrix()
    g = phi @ spla.splu(s_hat).solve(phi.T.toarray())
    band = integ.step_factor.band
    n = band.shape[1]
    lower = np.zeros((n, n))
    for o in range(band.shape[0]):
        j = np.arange(n - o)
        lower[j + o, j] = band[o, : n - o]
    np.testing.assert_allclose(lower @ lower.T, 0.5 * (g + g.T), rtol=0, atol=1e-10 * np.abs(g).max())


def constrained_frequencies(models, count):
    """Independent of lss_core.modal: dense eigh on an orthonormal null-space basis of Φ (Hz)."""
    st = build_structure(models)
    basis = la.null_space(st.constraint_matrix().toarray())
    k = basis.T @ st.stiffness_matrix().toarray() @ basis
    m = basis.T @ st.mass_matrix().toarray() @ basis
    return np.sqrt(la.eigh(k, m, eigvals_only=True, subset_by_index=[0, count - 1])) / (2 * np.pi)


@pytest.mark.parametrize("n_panels", [1, 3])
def test_modes_mdma_tdma_and_an_orthonormal_null_space_agree(panel_2x1, truss_bay13, n_panels):
    # With a truss the stiff rods (EA/L ~ 5e6 N/m) set a round-off floor of ~1e-8 (docs/checks.md section 2).
    for models, rtol in (([panel_2x1] * n_panels, 1e-9), ([truss_bay13] + [panel_2x1] * n_panels, 5e-8)):
        ref = constrained_frequencies(models, 4)
        for method in ("mdma", "tdma"):
            np.testing.assert_allclose(natural_frequencies(models, 4, method), ref, rtol=rtol)


def test_wing_frequencies_fall_with_every_panel_and_bracket_beam_theory(panel_2x1):
    """The Fig. 5 analogue for panels: f1 per stage of a wing assembled panel by panel."""
    f1 = np.array([natural_frequencies([panel_2x1] * n, 1)[0] for n in range(1, 7)])
    assert np.all(np.diff(f1) < 0)
    # A cantilevered plate strip lies between the beam with E b h³/12 and the one with D b (plane strain).
    for n, f in ((1, f1[0]), (6, f1[5])):
        length = 2.0 * n + 0.02 * (n - 1)
        beam = 1.87510407**2 / (2 * np.pi) * np.sqrt(E * H**2 / (12 * RHO * length**4))
        assert beam < f < beam / np.sqrt(1 - NU**2) * (length / (2.0 * n)) ** 2
    assert f1[0] == pytest.approx(2.1, rel=0.02) and f1[5] == pytest.approx(0.057, rel=0.02)


def test_undamped_wing_conserves_energy_with_rho_inf_one(panel_2x1):
    """Released from a static tip deflection, no load, no damping, ρ∞ = 1: E = ½vᵀMv + ½qᵀKq stays."""
    import dataclasses

    import scipy.sparse as sp

    undamped = dataclasses.replace(panel_2x1, damping=sp.csr_matrix(panel_2x1.damping.shape), parameters={})
    st = build_structure([undamped] * 3)
    k, m, phi = st.stiffness_matrix(), st.mass_matrix(), st.constraint_matrix()
    f = st.frame_force_matrix("tip") @ np.array([0.0, 0.0, 1.0])
    basis = st.constraint_null_space()
    q0 = basis @ spla.spsolve((basis.T @ k @ basis).tocsc(), basis.T @ f)
    integ = MDMAIntegrator(st, 0.01, 1.0)
    integ.q = q0
    zero = np.zeros((3, 2))
    integ.initialize(zero)
    e0 = 0.5 * q0 @ (k @ q0)
    for _ in range(500):
        integ.step(zero)
    e = 0.5 * integ.v @ (m @ integ.v) + 0.5 * integ.q @ (k @ integ.q)
    assert abs(e - e0) < 1e-8 * e0
    assert np.abs(phi @ integ.q).max() < 1e-12 * np.abs(q0).max()


def test_appending_a_panel_costs_the_same_at_400_panels_as_at_20(panel_2x1):
    """Constant-time append (issue 9) holds for panels: one block row of the factor, no O(N) rebuild."""
    import time

    st = MDMAStructure()
    st.append(panel_2x1)
    integ = MDMAIntegrator(st, 0.01, 0.9)
    cost = []
    for _ in range(400):
        t0 = time.perf_counter()
        integ.append(panel_2x1)
        cost.append(time.perf_counter() - t0)
    early, late = np.median(cost[10:40]), np.median(cost[-30:])
    assert late < 4.0 * early, (early, late)  # an O(N) append would be ~10-20 times dearer at the end
    assert integ.layout.phi_dofs.shape[1] == 3  # Eq. 1 rows: w_j, θy_j, w_k
