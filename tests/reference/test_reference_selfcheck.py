"""Self checks of the dense reference oracle against independent facts."""

import math

import dense_mdma as ref
import numpy as np
import pytest


@pytest.fixture(scope="module")
def sub():
    return ref.truss_bay13()


# ----------------------------------------------------------------- substructure
def test_rod_counts_and_lengths():
    rods = ref.rod_list()
    assert len(rods) == 174
    X = ref.local_coords()
    L = np.array([np.linalg.norm(X[ref.local_node(fb, cb)] - X[ref.local_node(fa, ca)]) for fa, ca, fb, cb in rods])
    assert np.sum(np.isclose(L, 1.5)) == 52 + 56
    assert np.sum(np.isclose(L, 1.5 * math.sqrt(2))) == 52 + 14
    assert abs(1.5 * math.sqrt(2) - 2.1213) < 1e-4
    # no rod repeated
    assert len({tuple(sorted((ref.local_node(a, b), ref.local_node(c, d)))) for a, b, c, d in rods}) == 174


@pytest.mark.parametrize("key", ["M_consistent", "M_lumped"])
def test_mass(sub, key):
    assert sub[key].shape == (168, 168)
    assert ref.total_mass(sub[key]) == pytest.approx(81.5419, abs=1e-4)
    # independent: rho A sum(L) = 2700 * 1e-4 * (108 * 1.5 + 66 * 1.5 sqrt 2)
    assert ref.total_mass(sub[key]) == pytest.approx(2700 * 1e-4 * (108 * 1.5 + 66 * 1.5 * math.sqrt(2)), rel=1e-13)


def test_symmetry(sub):
    for key in ("K", "M_consistent", "M_lumped", "C"):
        A = sub[key]
        assert np.max(np.abs(A - A.T)) <= 1e-14 * np.max(np.abs(A))
    assert np.allclose(sub["C"], 0.002 * sub["K"], rtol=0, atol=0)
    assert np.count_nonzero(sub["M_lumped"] - np.diag(np.diag(sub["M_lumped"]))) == 0


def test_six_rigid_body_modes(sub):
    K = sub["K"]
    ev = np.linalg.eigvalsh(K)
    lam_max = ev[-1]
    assert np.sum(np.abs(ev) < 1e-10 * lam_max) == 6
    assert ev[6] > 1e-6 * lam_max
    # the 3 translations and 3 small rotations are zero-energy motions
    X = ref.local_coords()
    R = []
    for d in range(3):
        u = np.zeros((56, 3))
        u[:, d] = 1.0
        R.append(u.ravel())
    for axis in np.eye(3):
        R.append(np.cross(axis, X).ravel())
    R = np.array(R).T
    assert np.linalg.matrix_rank(R) == 6
    assert np.max(np.abs(K @ R)) < 1e-8 * np.max(np.abs(K))
    # M positive definite
    assert np.linalg.eigvalsh(sub["M_consistent"])[0] > 0


# ----------------------------------------------------------------- assembled models
def test_mdma_layout():
    n = 3
    mod = ref.mdma_model(n)
    Phi = mod["Phi"]
    assert mod["M"].shape == (504, 504) and Phi.shape == (36, 504)
    # boundary rows first: u(1, frame 0, c) = 0, x,y,z per corner
    for c in range(4):
        for comp in range(3):
            row = Phi[3 * c + comp]
            assert row[3 * (4 * 0 + c) + comp] == 1.0 and np.count_nonzero(row) == 1
    # interface s=2 -> 3, corner 1, z component
    row = Phi[12 * 2 + 3 * 1 + 2]
    assert row[168 * 1 + 3 * (4 * 13 + 1) + 2] == 1.0
    assert row[168 * 2 + 3 * (4 * 0 + 1) + 2] == -1.0
    assert np.linalg.matrix_rank(Phi) == 36
    # block diagonal: no coupling between substructures
    assert not np.any(mod["K"][:168, 168:])


@pytest.mark.parametrize("n", [1, 2, 3])
def test_tdma_equals_projection_of_mdma(n):
    """The merged model equals E^T (MDMA) E, E the merged-node expansion."""
    md, td = ref.mdma_model(n), ref.tdma_model(n)
    E = ref.expansion_matrix(n)
    assert td["K"].shape == (156 * n, 156 * n)
    assert np.max(np.abs(md["Phi"] @ E)) == 0.0
    for key in ("K", "M"):
        A = E.T @ md[key] @ E
        assert np.max(np.abs(A - td[key])) <= 1e-12 * np.max(np.abs(A))
        assert np.max(np.abs(td[key] - td[key].T)) <= 1e-14 * np.max(np.abs(td[key]))
    # constrained structure: K positive definite
    assert np.linalg.eigvalsh(td["K"])[0] > 0


# ----------------------------------------------------------------- frequencies
def test_first_frequency_stage1():
    f = ref.frequencies(1, 3, method="mdma")
    assert f[0] == pytest.approx(2.73297, rel=1e-5)
    assert ref.frequencies(1, 1, method="tdma")[0] == pytest.approx(2.73297, rel=1e-5)
    # Euler-Bernoulli cantilever (EI from the 4 longerons) is stiffer, within 5 %
    EI = 70e9 * 4 * 1e-4 * 0.75**2
    mu = 81.5419 / 19.5
    f_eb = 1.8751**2 / (2 * math.pi) * math.sqrt(EI / (mu * 19.5**4))
    assert 0.93 < f[0] / f_eb < 1.0


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
def test_mdma_tdma_frequencies_agree(mass):
    prev = np.inf
    for n in range(1, 5):
        fm = ref.frequencies(n, 3, method="mdma", mass=mass)
        ft = ref.frequencies(n, 3, method="tdma", mass=mass)
        assert np.max(np.abs(fm - ft) / ft) < 1e-9
        raw = ref.frequencies(n, 3, method="tdma", mass=mass, refine=False)
        assert np.max(np.abs(raw - ft) / ft) < 1e-7
        assert fm[0] < prev  # F18: falls with every stage
        prev = fm[0]


def test_lumped_below_consistent():
    # lumped mass puts more inertia at the nodes: lower frequencies
    assert np.all(ref.frequencies(2, 3, mass="lumped") < ref.frequencies(2, 3))


# ----------------------------------------------------------------- time integration
def test_chung_hulbert_parameters():
    am, af, g, b = ref.chung_hulbert(1.0)
    assert (am, af, g, b) == (0.5, 0.5, 0.5, 0.25)
    am, af, g, b = ref.chung_hulbert(0.9)
    assert am == pytest.approx(0.8 / 1.9) and af == pytest.approx(0.9 / 1.9)
    assert g == pytest.approx(0.5 - am + af) and b == pytest.approx((1 - am + af) ** 2 / 4)


@pytest.fixture(scope="module")
def v6_short():
    return {m: ref.simulate("v6", t_end=3.0, method=m) for m in ("mdma", "tdma")}


def test_v6_mdma_vs_tdma(v6_short):
    a, b = v6_short["mdma"], v6_short["tdma"]
    assert a["t"].shape == (301,) and a["tip_z"].shape == (301, 6)
    assert np.array_equal(a["t"], np.arange(301) * 0.01)
    for key in ("tip_z", "y", "ydot"):
        peak = np.max(np.abs(b[key]))
        assert peak > 0
        assert np.max(np.abs(a[key] - b[key])) < 1e-7 * peak
    assert np.all(a["u"] == 0)


def test_v6_constraint_residual(v6_short):
    a = v6_short["mdma"]
    assert a["constraint_residual"].shape == (301,)
    assert np.max(a["constraint_residual"]) < 1e-13 * np.max(np.abs(a["tip_z"])) + 1e-15
    assert np.all(v6_short["tdma"]["constraint_residual"] == 0)


def test_v6_starts_at_rest_and_moves_along_load(v6_short):
    a = v6_short["mdma"]
    assert np.all(a["tip_z"][0] == 0) and np.all(a["ydot"][0] == 0)
    # +z load: the outer tip moves in +z, and more than the inner ones
    assert np.max(a["tip_z"][:, -1]) > 0.01
    assert np.all(np.max(a["tip_z"], axis=0)[1:] > np.max(a["tip_z"], axis=0)[:-1])


def test_c5_mdma_vs_tdma_short():
    a = ref.simulate("c5", t_end=3.0, method="mdma")
    b = ref.simulate("c5", t_end=3.0, method="tdma")
    for key in ("tip_z", "y", "ydot", "u"):
        peak = np.max(np.abs(b[key]))
        assert peak > 0
        assert np.max(np.abs(a[key] - b[key])) < 1e-7 * peak
    assert np.all(a["u"][0] == 0)  # at rest, y = ydot = 0
    # U = Kp y + Kd ydot + consensus terms, recomputed from the outputs
    Gy, Gv = ref.consensus_gains(5)
    assert np.allclose(a["u"], a["y"] @ Gy.T + a["ydot"] @ Gv.T, rtol=1e-12, atol=1e-15)
    assert Gv[4, 4] == 50 + 1 and Gv[0, 0] == 5 + 1 and Gy[2, 2] == 100 + 20


def test_static_limit_stage1():
    """Long-time mean of the damped step response equals K^-1 F."""
    P = 0.5
    r = ref.simulate("v1", t_end=30.0, method="mdma")
    assert r["tip_z"].shape == (3001, 1)
    static = ref.static_tip_deflection(1, P)[0]
    # independent: the MDMA saddle-point static solve gives the same
    mod = ref.mdma_model(1)
    _Ssens, Stip = ref.selection(1, "mdma")
    A = np.block([[mod["K"], mod["Phi"].T], [mod["Phi"], np.zeros((12, 12))]])
    q = np.linalg.solve(A, np.r_[Stip[:, 0] * P, np.zeros(12)])[:168]
    assert Stip[:, 0] @ q == pytest.approx(static, rel=1e-9)
    # Euler-Bernoulli P L^3 / 3 EI (plus shear flexibility): same order, larger
    EI = 70e9 * 4 * 1e-4 * 0.75**2
    assert 1.0 < static / (P * 19.5**3 / (3 * EI)) < 1.2
    late = r["t"] >= 15.0
    assert np.mean(r["tip_z"][late, 0]) == pytest.approx(static, rel=0.02)
    assert r["tip_z"][-1, 0] == pytest.approx(static, rel=0.02)
    # step load with light damping: overshoot close to 2x static
    assert 1.8 < np.max(r["tip_z"][:, 0]) / static < 2.05
