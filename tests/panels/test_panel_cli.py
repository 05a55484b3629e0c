"""The command line on panels, from outside (subprocesses, a private database): issue 13 acceptance."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

LSS = [sys.executable, "-m", "lss_cli.main"]
LEISSA_CFFF = np.array([3.492, 8.525, 21.43])


def lss(args, tmp_path):
    env = {**os.environ, "LSS_DATABASE": str(tmp_path / "db.sqlite")}
    env.pop("LSS_SEED", None)
    proc = subprocess.run([*LSS, *args], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc.stdout


def test_lss_modes_leissa_cfff_is_within_one_percent_of_leissa(tmp_path):
    out = json.loads(lss(["modes", "--plan", "leissa_cfff", "--count", "3", "--json"], tmp_path))
    f = np.array(out["stages"][0]["frequencies_hz"])
    a, h, e, nu, rho = 1.0, 0.01, 70e9, 0.3, 2700.0  # the plan's plate (docs/model.md section 8)
    d = e * h**3 / (12 * (1 - nu**2))
    lam = 2 * np.pi * f * a**2 * np.sqrt(rho * h / d)
    assert np.all(np.abs(lam / LEISSA_CFFF - 1) < 0.01), lam


def test_lss_modes_solar_wing6_gives_six_falling_stages(tmp_path):
    out = json.loads(lss(["modes", "--plan", "solar_wing6", "--count", "2", "--json"], tmp_path))
    f1 = [s["frequencies_hz"][0] for s in out["stages"]]
    assert [s["stage"] for s in out["stages"]] == [1, 2, 3, 4, 5, 6]
    assert all(np.diff(f1) < 0)
    tdma = json.loads(lss(["modes", "--plan", "solar_wing6", "--count", "2", "--json", "--method", "tdma"], tmp_path))
    np.testing.assert_allclose(
        [s["frequencies_hz"] for s in tdma["stages"]], [s["frequencies_hz"] for s in out["stages"]], rtol=1e-9
    )


@pytest.mark.parametrize(("plan", "t_end"), [("solar_wing6", "4"), ("sps_segment", "20")])
def test_lss_simulate_mdma_equals_tdma_and_the_commands_are_eq23(tmp_path, eq23_commands, plan, t_end):
    res = {}
    for method in ("mdma", "tdma"):
        out = tmp_path / f"{plan}_{method}.npz"
        lss(["simulate", plan, "--t-end", t_end, "--method", method, "--out", str(out)], tmp_path)
        res[method] = np.load(out)
    a, b = res["mdma"], res["tdma"]
    peak = np.nanmax(np.abs(a["tip_z"]))
    assert peak > 1e-3
    for key in ("tip_z", "y", "ydot", "u"):
        np.testing.assert_allclose(a[key], b[key], rtol=0, atol=1e-9 * np.nanmax(np.abs(a[key])), equal_nan=True)
    assert a["constraint_residual"].max() < 1e-12 * peak
    full = ~np.isnan(a["y"]).any(axis=1)  # the steps with every substructure attached
    np.testing.assert_allclose(a["u"][full], eq23_commands(a["y"][full], a["ydot"][full]), rtol=1e-12, atol=1e-15)
    assert np.all(a["tip_z"][0, ~np.isnan(a["tip_z"][0])] == 0.0)  # starts at rest
    from lss_plots.sources import load_npz

    types = load_npz(tmp_path / f"{plan}_mdma.npz").types  # the plots take the model figures' types from the file
    assert types[-1] == "panel_2x1" and len(types) == a["y"].shape[1]
