"""The model files (.npz, .mat) and python-control give back the model, and the CLI writes them."""

import json

import numpy as np
import pytest
import scipy.io
import scipy.sparse as sp

from lss_core.dynamics.modal import natural_frequencies
from lss_core.linear.export import load_npz_matrix, save_model, to_control
from lss_core.linear.state_space import linearize_stage, load_values, sampled_response
from lss_core.plan import load_plan


@pytest.fixture(scope="module")
def c5_closed(db):
    return linearize_stage(load_plan("c5", sequences=db.sequence), db.load_model, 3, "closed")


def test_loadmat_gives_the_same_matrices_and_names(c5_closed, tmp_path):
    path = save_model(c5_closed, tmp_path / "c5.mat")
    mat = scipy.io.loadmat(path)
    for name in "abcde":
        np.testing.assert_array_equal(mat[name.upper()], getattr(c5_closed, name))
    assert [str(x[0]) for x in mat["input_names"].ravel()] == ["U_1", "U_2", "U_3"]
    assert [str(x[0]) for x in mat["output_names"].ravel()][-1] == "ydot_3"
    assert json.loads(str(mat["metadata"][0]))["loop"] == "closed"


def test_npz_keeps_dense_and_sparse_matrices(db, c5_closed, tmp_path):
    with np.load(save_model(c5_closed, tmp_path / "c5.npz")) as data:
        np.testing.assert_array_equal(data["A"], c5_closed.a)
        assert list(data["disturbance_names"]) == ["w_1"]
    sparse = linearize_stage(load_plan("c5", sequences=db.sequence), db.load_model, 3, "open", dense=False)
    with np.load(save_model(sparse, tmp_path / "sparse.npz")) as data:
        assert (load_npz_matrix(data, "A") != sparse.a).nnz == 0
        assert (load_npz_matrix(data, "M") != sparse.mass).nnz == 0
        assert sp.issparse(load_npz_matrix(data, "M"))


def test_python_control_reproduces_lss_modes_and_the_exact_response(db, c5_closed):
    control = pytest.importorskip("control")
    plan = load_plan("c5", sequences=db.sequence)
    open_model = linearize_stage(plan, db.load_model, 3, "open")
    system = to_control(open_model, disturbances=True)
    assert system.input_labels == ["U_1", "U_2", "U_3", "w_1"]
    undamped = to_control(linearize_stage(plan, db.load_model, 3, "open"))
    n = undamped.nstates // 2
    omega2 = np.sort(np.linalg.eigvals(-undamped.A[n:, :n]).real)
    expected = natural_frequencies([db.load_model(s.type_name) for s in plan.stages[:3]], 6)
    np.testing.assert_allclose(np.sqrt(omega2[:6]) / (2 * np.pi), expected, rtol=1e-8)
    # Closed loop: the response to W held over each step, from python-control's own discretization.
    closed = to_control(c5_closed, disturbances=True)
    h, steps = 0.01, 300
    discrete = control.c2d(closed, h, method="zoh")
    w = load_values(plan.loads, np.arange(steps + 1) * h)
    u = np.vstack([np.zeros((3, steps + 1)), w.T])
    response = control.forced_response(discrete, U=u, T=np.arange(steps + 1) * h)
    ours = sampled_response(c5_closed, h, w)
    np.testing.assert_allclose(response.outputs.T, ours, atol=1e-9 * np.abs(ours).max(), rtol=0)


def test_lss_linearize_writes_the_model_and_names_a_bad_stage(db, tmp_path, capsys):
    from lss_cli.main import main

    out = tmp_path / "m.mat"
    common = ["--plan", "c5", "--database", str(db.path)]
    assert main(["linearize", *common, "--stage", "2", "--loop", "closed", "--out", str(out)]) == 0
    assert "2 inputs U" in capsys.readouterr().out
    assert scipy.io.loadmat(out)["A"].shape == (2 * 2 * 156, 2 * 2 * 156)  # 156 independent DOF per truss
    assert main(["linearize", *common, "--stage", "9", "--out", str(out)]) == 2
    assert "--stage" in capsys.readouterr().err


def test_lss_stability_prints_every_stage_and_draws_the_figures(db, tmp_path, capsys):
    from lss_cli.main import main

    out = tmp_path / "figs"
    assert main(["stability", "--plan", "c5", "--database", str(db.path), "--stages", "1-3", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    rows = [line.split() for line in text.splitlines() if line.split() and line.split()[0].isdigit()]
    assert [r[0] for r in rows] == ["1", "2", "3"] and all(r[-1] == "yes" for r in rows)
    assert sorted(p.name for p in out.iterdir()) == ["damping.png"] + [f"poles_stage000{k}.png" for k in (1, 2, 3)]
    assert main(["stability", "--plan", "c5", "--database", str(db.path), "--stages", "2", "--json", "--no-plots"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["stages"][0]["stage"] == 2 and doc["stages"][0]["stable"] is True
