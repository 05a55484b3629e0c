"""Natural frequencies per stage (docs/model.md case F18)."""

import itertools

import numpy as np
import pytest

from lss_core.dynamics.modal import natural_frequencies


def test_first_frequency_of_stage_one_matches_the_reference_fe_code(truss_bay13):
    # 2.73297 Hz from an independent finite-element code (TOOLCHAIN.md).
    f = natural_frequencies([truss_bay13], 6, "mdma")
    assert abs(f[0] - 2.73297) < 5e-6 * 2.73297


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_mdma_and_tdma_frequencies_agree(truss_bay13, mass):
    for n in (1, 2, 3, 5, 8, 18):
        a = natural_frequencies([truss_bay13] * n, 6, "mdma", mass)
        b = natural_frequencies([truss_bay13] * n, 6, "tdma", mass)
        # Rayleigh-quotient refinement removes the ~1e-8 eigensolver round-off of the soft truss. The
        # modes come in pairs (bending in y and in z) only 1e-6 apart: a vector that mixes the two
        # of a pair has a quotient between them, so how far the refinement gets depends on the BLAS
        # kernels of the CPU (measured at N = 18: 1e-12 on one machine, 3e-11 on an AMD EPYC).
        assert np.allclose(a, b, rtol=1e-10, atol=0), (n, a, b)


def test_unrefined_eigensolvers_agree_to_the_round_off_floor(truss_bay13):
    for n in (3, 18):
        a = natural_frequencies([truss_bay13] * n, 6, "mdma", refine=False)
        b = natural_frequencies([truss_bay13] * n, 6, "tdma", refine=False)
        assert np.allclose(a, b, rtol=5e-8, atol=0)


def test_first_frequency_falls_with_every_stage(truss_bay13):
    first = [natural_frequencies([truss_bay13] * n, 1, "mdma")[0] for n in range(1, 19)]
    assert all(b < a for a, b in itertools.pairwise(first))


def test_cantilever_scaling_of_the_first_bending_frequency(truss_bay13):
    """Euler-Bernoulli: f1 ∝ 1/L² for a slender cantilever of uniform section."""
    f6 = natural_frequencies([truss_bay13] * 6, 1)[0]
    f12 = natural_frequencies([truss_bay13] * 12, 1)[0]
    assert abs(f6 / f12 - 4.0) < 0.05


def test_lumped_mass_lowers_the_frequencies(truss_bay13):
    c = natural_frequencies([truss_bay13] * 2, 6, "mdma", "consistent")
    lumped = natural_frequencies([truss_bay13] * 2, 6, "mdma", "lumped")
    assert np.all(lumped < c)


def test_first_frequency_at_stage_1000_follows_the_cantilever_law():
    """f1 ∝ 1/L² from stage 100 to 1000: 2.86e-6 Hz, found by shift-invert plus the Rayleigh quotient.

    The eigensolver's own value is far off there (its operator K⁻¹ is conditioned ~1e19);
    the quotient of its mode must not be.
    """
    from lss_core.dynamics.truss import build_truss_model, truss_bay13_spec

    model = build_truss_model("truss_bay13", truss_bay13_spec())
    f100 = natural_frequencies([model] * 100, 1)[0]
    check = {}
    f1000 = natural_frequencies([model] * 1000, 1, check=check)[0]
    assert abs(f1000 / f100 - 0.01) < 1e-4 * 0.01
    assert 2.8e-6 < f1000 < 2.9e-6
    assert check["max_rel_gap"] > 1e-3  # the quotient is what makes it right
