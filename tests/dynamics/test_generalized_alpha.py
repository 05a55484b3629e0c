"""Generalized-α on the index-3 DAE (docs/model.md section 5)."""

import math

import numpy as np
import pytest
import scipy.sparse as sp

from lss_core.dynamics.assembly import build_structure
from lss_core.dynamics.generalized_alpha import GeneralizedAlphaParameters
from lss_core.dynamics.mdma_integrator import MDMAIntegrator
from lss_core.dynamics.sparse_integrator import SparseIntegrator
from lss_core.dynamics.truss import TrussSpec, build_truss_model, truss_bay13_spec


def test_chung_hulbert_parameters():
    p = GeneralizedAlphaParameters.from_rho_inf(1.0)
    assert (p.alpha_m, p.alpha_f, p.gamma, p.beta) == (0.5, 0.5, 0.5, 0.25)
    p = GeneralizedAlphaParameters.from_rho_inf(0.9)
    assert math.isclose(p.alpha_m, 0.8 / 1.9) and math.isclose(p.alpha_f, 0.9 / 1.9)
    assert math.isclose(p.gamma, 0.5 - p.alpha_m + p.alpha_f)
    assert math.isclose(p.beta, 0.25 * (1 - p.alpha_m + p.alpha_f) ** 2)
    with pytest.raises(ValueError):
        GeneralizedAlphaParameters.from_rho_inf(1.5)


def _oscillator_error(h, rho_inf, t_end=2.0):
    """Max error of a free undamped oscillator against cos(ω t)."""
    omega = 2 * math.pi
    integ = SparseIntegrator(
        sp.eye(1), sp.csr_matrix((1, 1)), omega**2 * sp.eye(1), sp.csr_matrix((1, 1)), None, h, rho_inf
    )
    integ.q[:] = 1.0
    integ.initialize(np.zeros(1))
    err = 0.0
    for _ in range(round(t_end / h)):
        integ.step(np.zeros(1))
        err = max(err, abs(integ.q[0] - math.cos(omega * integ.t)))
    return err


@pytest.mark.parametrize("rho_inf", [1.0, 0.9, 0.5, 0.0])
def test_second_order_convergence_against_the_analytic_oscillator(rho_inf):
    errors = [_oscillator_error(h, rho_inf) for h in (0.01, 0.005, 0.0025)]
    rates = [math.log2(errors[i] / errors[i + 1]) for i in range(2)]
    assert all(1.9 < r < 2.1 for r in rates), rates


def test_second_order_convergence_on_the_constrained_truss(truss_bay13):
    """Richardson: successive differences of tip_z shrink by 4 when h halves."""

    def tip(h):
        st = build_structure([truss_bay13] * 2)
        integ = MDMAIntegrator(st, h, 0.9)
        f = np.zeros((2, 2))
        f[:, 1] = 0.5
        integ.initialize(f)
        for _ in range(round(0.5 / h)):
            integ.step(f)
        return integ.q[st.frame_z_dofs("tip")].mean(axis=1)

    a, b, c = tip(0.004), tip(0.002), tip(0.001)
    ratio = np.linalg.norm(a - b) / np.linalg.norm(b - c)
    assert 3.6 < ratio < 4.4, ratio


def _undamped_truss():
    spec = truss_bay13_spec()
    return build_truss_model("truss_undamped", TrussSpec(**{**spec.__dict__, "damping_beta": 0.0}))


def test_energy_is_conserved_for_rho_inf_one_without_damping_or_load():
    model = _undamped_truss()
    st = build_structure([model] * 3)
    integ = MDMAIntegrator(st, 0.01, 1.0)
    # Initial state: static deflection under a tip load, then released.
    m, k, phi = st.mass_matrix(), st.stiffness_matrix(), st.constraint_matrix()
    f = st.frame_force_matrix("tip") @ np.array([0.0, 0.0, 5.0])
    kkt = sp.bmat([[k, phi.T], [phi, None]], format="csc")
    integ.q = sp.linalg.spsolve(kkt, np.concatenate([f, np.zeros(phi.shape[0])]))[: st.n_dof]
    zero = np.zeros((3, 2))
    integ.initialize(zero)

    def energy():
        return 0.5 * integ.v @ (m @ integ.v) + 0.5 * integ.q @ (k @ integ.q)

    e0 = energy()
    drift = 0.0
    for _ in range(1000):
        integ.step(zero)
        drift = max(drift, abs(energy() - e0))
    # Round-off floor: products with K lose ~1e-9 relative (TOOLCHAIN.md).
    assert e0 > 0 and drift < 1e-8 * e0


def test_numerical_dissipation_for_rho_inf_below_one():
    model = _undamped_truss()
    st = build_structure([model] * 2)
    integ = MDMAIntegrator(st, 0.01, 0.5)
    rng = np.random.default_rng(0)
    v0 = rng.standard_normal(st.n_dof)
    phi = st.constraint_matrix().toarray()
    v0 -= np.linalg.pinv(phi) @ (phi @ v0)  # admissible velocity
    integ.v = v0
    integ.initialize(np.zeros((2, 2)))
    m, k = st.mass_matrix(), st.stiffness_matrix()
    e = [0.5 * integ.v @ (m @ integ.v) + 0.5 * integ.q @ (k @ integ.q)]
    for _ in range(200):
        integ.step(np.zeros((2, 2)))
        e.append(0.5 * integ.v @ (m @ integ.v) + 0.5 * integ.q @ (k @ integ.q))
    assert e[-1] < 0.9 * e[0]


def test_block_integrator_equals_direct_sparse_factorisation(truss_bay13):
    n = 4
    st = build_structure([truss_bay13] * n)
    fast = MDMAIntegrator(st, 0.01, 0.9)
    b = sp.hstack([st.frame_force_matrix("actuator"), st.frame_force_matrix("tip")]).tocsr()
    order = np.arange(2 * n).reshape(2, n).T.ravel()  # ravelled (N, 2) -> columns
    direct = SparseIntegrator(
        st.mass_matrix(), st.damping_matrix(), st.stiffness_matrix(), b[:, order], st.constraint_matrix(), 0.01, 0.9
    )
    f = np.zeros((n, 2))
    f[:, 1] = 0.5
    f[:, 0] = -0.3
    fast.initialize(f)
    direct.initialize(f)
    peak = err = lam_err = 0.0
    for _ in range(500):
        fast.step(f)
        direct.step(f)
        peak = max(peak, abs(fast.q).max())
        err = max(err, abs(fast.q - direct.q).max())
        lam_err = max(lam_err, abs(fast.lam - direct.lam).max() / abs(direct.lam).max())
    assert err < 1e-9 * peak
    assert lam_err < 1e-6


def test_general_damping_path_equals_direct_sparse_factorisation(truss_bay13):
    """A type whose C̄ is not β K̄ takes the general d x 3d operator path."""
    from dataclasses import replace

    damping = (0.002 * truss_bay13.stiffness + 0.05 * truss_bay13.mass_matrix()).tocsr()
    params = {k: v for k, v in truss_bay13.parameters.items() if k != "damping_beta"}
    model = replace(truss_bay13, damping=damping, parameters=params)
    st = build_structure([model] * 3)
    fast = MDMAIntegrator(st, 0.01, 0.9)
    grp = fast.layout.groups[0]
    assert fast.step_factor.type_ops[id(grp.model)].extra.kind == "general"
    b = sp.hstack([st.frame_force_matrix("actuator"), st.frame_force_matrix("tip")]).tocsr()
    direct = SparseIntegrator(
        st.mass_matrix(),
        st.damping_matrix(),
        st.stiffness_matrix(),
        b[:, [0, 3, 1, 4, 2, 5]],
        st.constraint_matrix(),
        0.01,
        0.9,
    )
    f = np.tile([-0.2, 0.5], (3, 1))
    fast.initialize(f)
    direct.initialize(f)
    for _ in range(300):
        fast.step(f)
        direct.step(f)
    assert np.abs(fast.q - direct.q).max() < 1e-9 * np.abs(direct.q).max()


def test_constraint_residuals_at_round_off_every_step(truss_bay13):
    st = build_structure([truss_bay13] * 6)
    integ = MDMAIntegrator(st, 0.01, 0.9)
    f = np.zeros((6, 2))
    f[:, 1] = 0.5
    integ.initialize(f)
    res_q, res_v, peak_q, peak_v = [], [], 0.0, 0.0
    for _ in range(1000):
        integ.step(f)
        rq, rv = integ.constraint_residuals()
        res_q.append(rq)
        res_v.append(rv)
        peak_q, peak_v = max(peak_q, abs(integ.q).max()), max(peak_v, abs(integ.v).max())
    # Φ q̇ is not enforced directly: its round-off, amplified by 1/(β h), stays bounded (|eig| = ρ∞).
    assert max(res_q) < 1e-13 * peak_q and max(res_v) < 1e-11 * peak_v
