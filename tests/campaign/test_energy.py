"""The final-energy metrics (final_kinetic_J, final_strain_J, final_energy_J), checked from outside.

- against ½ q̇ᵀ M q̇ + ½ qᵀ K q of the assembled model (block-diagonal M and K
  of the MDMA structure, the merged matrices of TDMA) in the run's final state;
- against an invariant: an undamped structure (C̄ = 0, β = 0) stepped with
  ρ∞ = 1 keeps its energy once the load has ended, so the final energy of the
  same run ended at 1, 2 and 4 s is the same; damped, it falls; MDMA and TDMA
  (two models of one structure) give the same energy;
- a campaign case's row carries them.
"""

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from lss_core.campaign.metrics import METRICS, mechanical_energy
from lss_core.offline import simulate_plan
from lss_core.plan import parse_plan


@pytest.fixture(scope="module")
def truss(campaign_db):
    from lss_core.database import open_database

    with open_database(campaign_db, create=False) as db:
        yield db.load_model("truss_bay13")


def undamped(model):
    return dataclasses.replace(
        model,
        damping=sp.csr_matrix(model.damping.shape),
        parameters={**model.parameters, "damping_beta": 0.0},
    )


def plan(t_end, rho_inf=1.0, n=3, controller=False):
    """n truss bays, a 2 N push on the newest tip for 0.3 s, then free."""
    return parse_plan(
        {
            "plan": {
                "name": "energy",
                "t_end": t_end,
                "rho_inf": rho_inf,
                "stages": [{"type": "truss_bay13", "start": 0.0}] * n,
                "loads": [{"target": "newest", "frame": "tip", "force": 2.0, "start": 0.0, "end": 0.3}],
                "controller": {"enabled": controller},
            }
        },
        "energy test",
    )


def final(p, model, method):
    """(kinetic, strain) J by mechanical_energy, and by the assembled matrices, of the run's final state."""
    got = {}

    def at_end(sim):
        got["energy"] = mechanical_energy(sim)
        integ = sim.integrator
        if method == "mdma":
            m, k = integ.structure.mass_matrix(), integ.structure.stiffness_matrix()
        else:
            m, k = integ.model.mass, integ.model.stiffness
        q, v = np.array(integ.q), np.array(integ.v)
        got["assembled"] = (0.5 * v @ (m @ v), 0.5 * q @ (k @ q))

    result = simulate_plan(p, lambda name: model, method, at_end=at_end)
    assert result.t[-1] == pytest.approx(p.t_end)
    return got["energy"], got["assembled"]


@pytest.mark.parametrize("method", ["mdma", "tdma"])
def test_the_energy_is_that_of_the_assembled_matrices(truss, method):
    (kin, strain), (kin_ref, strain_ref) = final(plan(1.0, rho_inf=0.9), truss, method)
    assert kin > 1e-6 and strain > 1e-6  # the structure moves and is deformed at 1 s
    assert kin == pytest.approx(kin_ref, rel=1e-12)
    assert strain == pytest.approx(strain_ref, rel=1e-12)


@pytest.mark.parametrize("method", ["mdma", "tdma"])
def test_an_undamped_structure_keeps_its_energy_after_the_load(truss, method):
    model = undamped(truss)
    energies = [sum(final(plan(t_end), model, method)[0]) for t_end in (1.0, 2.0, 4.0)]
    kinetic = [final(plan(t_end), model, method)[0][0] for t_end in (1.0, 2.0)]
    assert energies[0] > 1e-4
    assert kinetic[0] != pytest.approx(kinetic[1], rel=1e-3)  # energy moves between its two forms ...
    assert energies[1] == pytest.approx(energies[0], rel=1e-9)  # ... and their sum stays
    assert energies[2] == pytest.approx(energies[0], rel=1e-9)


def test_damping_dissipates_and_both_methods_agree(truss):
    mdma = [sum(final(plan(t_end, rho_inf=0.9), truss, "mdma")[0]) for t_end in (1.0, 2.0, 4.0)]
    tdma = [sum(final(plan(t_end, rho_inf=0.9), truss, "tdma")[0]) for t_end in (1.0, 2.0, 4.0)]
    assert mdma[0] > mdma[1] > mdma[2] > 0
    assert mdma == pytest.approx(tdma, rel=1e-8)


def test_a_case_row_has_the_final_energy(truss, campaign_db, write_spec):
    from lss_core.campaign.cases import generate_cases
    from lss_core.campaign.runner import case_task, run_case
    from lss_core.campaign.spec import load_campaign
    from lss_core.database import open_database

    assert {"final_kinetic_J", "final_strain_J", "final_energy_J"} <= set(METRICS)
    spec = write_spec(
        """\
        campaign:
          plan: plan.yaml
          variations:
            - path: controller.gains.last.kd
              grid: {values: [50.0]}
        """
    )
    campaign = load_campaign(spec)
    with open_database(campaign_db, create=False) as db:
        case = generate_cases(campaign, db)[0]
    row = run_case(case_task(case, [], "mdma", campaign_db, 5e-4, False))["row"]
    assert row["status"] == "ok", row["error"]
    p = parse_plan(case.plan, "case")
    (kin, strain), _ = final(p, truss, "mdma")
    assert row["final_kinetic_J"] == kin and row["final_strain_J"] == strain
    assert row["final_energy_J"] == kin + strain > 0
