"""``lss`` checked from outside against the independent dense oracle (dense_mdma.py).

The oracle was written from docs/model.md alone, without reading the simulator:
its own element loop, its own constraint layout, a dense saddle-point LU.
These tests run the exact commands of the acceptance criteria.
"""

import json
import os
import subprocess
import sys

import dense_mdma
import numpy as np
import pytest

LSS = [sys.executable, "-m", "lss_cli.main"]


def _lss(*args, env):
    proc = subprocess.run([*LSS, *args], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


@pytest.fixture()
def env(isolated_db):
    return {**os.environ, "LSS_DATABASE": str(isolated_db)}


@pytest.mark.parametrize("mass", ["consistent", "lumped"])
@pytest.mark.parametrize("method", ["mdma", "tdma"])
def test_lss_modes_agrees_with_the_reference_to_1e6(env, mass, method):
    out = json.loads(
        _lss("modes", "--stages", "1-6", "--count", "6", "--method", method, "--mass", mass, "--json", env=env)
    )
    assert [s["stage"] for s in out["stages"]] == list(range(1, 7))
    for row in out["stages"]:
        ref = dense_mdma.frequencies(row["stage"], 6, "mdma", mass)
        assert np.allclose(row["frequencies_hz"], ref, rtol=1e-6, atol=0), row["stage"]


@pytest.mark.parametrize("case", ["v6", "c5"])
def test_lss_simulate_agrees_with_the_reference_to_1e6_of_the_peak(env, tmp_path, case):
    out = tmp_path / f"{case}.npz"
    _lss("simulate", case, "--out", str(out), env=env)
    got = np.load(out)
    ref = dense_mdma.simulate(case)
    assert got["t"].shape == ref["t"].shape and np.allclose(got["t"], ref["t"], rtol=0, atol=1e-12)
    for key in ("tip_z", "y", "ydot", "u"):
        assert got[key].shape == ref[key].shape, key
        peak = max(np.abs(ref[key]).max(), 1e-300)
        assert np.abs(got[key] - ref[key]).max() <= 1e-6 * peak, key
    assert got["constraint_residual"].shape == ref["constraint_residual"].shape
    assert got["constraint_residual"].max() < 1e-12 * np.abs(ref["tip_z"]).max()
