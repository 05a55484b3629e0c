"""MDMA and TDMA describe the same physics (docs/model.md sections 1 and 3)."""

import numpy as np
import pytest

from lss_core.offline import simulate_plan
from lss_core.plan import load_plan


@pytest.mark.parametrize("case", ["v6", "v18"])
def test_mdma_and_tdma_tip_responses_agree_to_1e7_of_the_peak(case, truss_bay13, sequences):
    plan = load_plan(case, sequences=sequences)
    mdma = simulate_plan(plan, lambda name: truss_bay13, "mdma")
    tdma = simulate_plan(plan, lambda name: truss_bay13, "tdma")
    peak = np.abs(tdma.tip_z).max()
    assert np.abs(mdma.tip_z - tdma.tip_z).max() < 1e-7 * peak
    assert np.abs(mdma.y - tdma.y).max() < 1e-7 * np.abs(tdma.y).max()
    # The paper reports a first-order-accurate agreement of 2.5e-4 m (V6); ours is at round-off.
    assert mdma.constraint_residual.max() < 1e-13 * peak


def test_static_limit_of_v6_matches_the_stiffness_solution(truss_bay13, sequences):
    """The damped response settles at K⁻¹ F (the ringing decays like exp(-β ω² t / 2))."""
    import scipy.sparse.linalg as spla

    from lss_core.dynamics.tdma import build_tdma

    plan = load_plan("v6", sequences=sequences).with_overrides(t_end=400.0, h=0.05)
    result = simulate_plan(plan, lambda name: truss_bay13, "mdma")
    model = build_tdma([truss_bay13] * 6)
    forces = np.zeros((6, 2))
    forces[:, 1] = 0.5
    static = spla.spsolve(model.stiffness.tocsc(), model.frame_force_matrix() @ forces.ravel())
    static_tip = static[model.frame_z_dofs("tip")].mean(axis=1)
    late = result.tip_z[-2000:].mean(axis=0)
    assert np.allclose(late, static_tip, rtol=0.02)


def test_mdma_and_tdma_agree_to_1e7_of_the_peak_at_n100(truss_bay13):
    """The two independent models at N = 100 (16,800 DOF, 1,200 multipliers), a load on every tip."""
    from lss_core.dynamics.assembly import build_structure
    from lss_core.dynamics.mdma_integrator import MDMAIntegrator
    from lss_core.dynamics.tdma import TDMAIntegrator

    n = 100
    mdma = MDMAIntegrator(build_structure([truss_bay13] * n), 0.01, 0.9)
    tdma = TDMAIntegrator([truss_bay13] * n, 0.01, 0.9)
    f = np.zeros((n, 2))
    f[:, 1] = 0.5
    f[:, 0] = -0.2
    mdma.initialize(f)
    tdma.initialize(f)
    tip_m, tip_t = mdma.frame_z_dofs("tip"), tdma.frame_z_dofs("tip")
    err = peak = 0.0
    for _ in range(150):
        mdma.step(f)
        tdma.step(f)
        zt = tdma.q[tip_t].mean(axis=1)
        peak = max(peak, np.abs(zt).max())
        err = max(err, np.abs(mdma.q[tip_m].mean(axis=1) - zt).max())
    assert peak > 0 and err < 1e-7 * peak
