"""Each case alone: ``lss simulate --plan DIR/cases/<id>/plan.yaml`` gives the case's arrays bit for bit."""

from __future__ import annotations

import numpy as np

from lss_cli.main import main
from lss_core.campaign.prepare import prepare_campaign, run_serial
from lss_core.campaign.spec import load_campaign

SPEC = """\
campaign:
  plan: plan.yaml
  samples: 1
  seed: 3
  variations:
    - path: controller.gains.last.kd
      grid: {values: [20.0]}
    - path: stages[*].material.youngs_modulus
      relative: true
      distribution: {kind: normal, mean: 1.0, std: 0.05}
    - path: loads[0].force
      distribution: {kind: lognormal, mu: 0.5, sigma: 0.2}
"""
ARRAYS = ("t", "tip_z", "y", "ydot", "u", "constraint_residual", "constraint_velocity_residual", "stage_start_step")


def same_bits(a, b) -> list[str]:
    return [k for k in ARRAYS if a[k].dtype != b[k].dtype or a[k].tobytes() != b[k].tobytes()]


def test_lss_simulate_of_a_case_plan_reproduces_it(write_spec, db, tmp_path, capsys):
    prepared = prepare_campaign(load_campaign(write_spec(SPEC)), tmp_path / "out", db, keep_histories=True)
    rows = run_serial(prepared)
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert prepared.database == prepared.directory.database_copy
    for case in prepared.cases:
        out = tmp_path / f"{case.id}.npz"
        argv = ["simulate", "--plan", str(prepared.directory.plan_file(case.id)), "--out", str(out)]
        argv += ["--database", str(prepared.database)]
        assert main(argv) == 0
        mine = np.load(prepared.directory.history_file(case.id))
        theirs = np.load(out)
        assert same_bits(mine, theirs) == []
    dispersed = prepared.cases[1]
    assert len(dispersed.types) == 5
    assert "truss_bay13-" in (prepared.directory.case_dir(dispersed.id) / "types.yaml").read_text()
    capsys.readouterr()
