"""lss campaign run (serial: no cluster) and report: the table, the figures, a rerun, Ctrl-C."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from lss_cli.main import main

GRID = """\
campaign:
  plan: plan.yaml
  variations:
    - path: controller.gains.last.kp
      grid: {values: [50.0, 200.0]}
    - path: controller.gains.last.kd
      grid: {values: [10.0, 50.0, -1.0]}
"""


def test_run_writes_one_row_per_case_and_a_rerun_runs_nothing(write_spec, campaign_db, tmp_path, capsys):
    spec, out = write_spec(GRID), tmp_path / "out"
    assert main(["campaign", "run", str(spec), "--out", str(out), "--serial", "--database", str(campaign_db)]) == 0
    text = capsys.readouterr().out
    assert "7 cases (0 done before, 7 to run)" in text and "7/7 cases done (2 failed)" in text
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert len(table) == 7 and len({r["id"] for r in table}) == 7
    assert sum(r["base"] for r in table) == 1
    failed = [r for r in table if r["status"] == "failed"]
    assert len(failed) == 2 and all(r["requested:controller.gains.last.kd"] == -1.0 for r in failed)
    assert all("controller.gains.last.kd" in r["error"] for r in failed)
    ok = [r for r in table if r["status"] == "ok"]
    for r in ok:
        assert r["peak_tip_m"] > 0 and r["wall_s"] > 0 and len(r["settling_s"]) == 5
        assert 0 < r["cpu_s"] <= r["wall_s"] + 0.01  # the thread's CPU time cannot exceed its wall time
        assert r["final_energy_J"] == pytest.approx(r["final_kinetic_J"] + r["final_strain_J"], rel=1e-15)
        assert r["param:controller.gains.last.kp"] in (50.0, 100.0, 200.0)
    assert {c for c in pq.read_schema(out / "results.parquet").names if c.startswith("param:")} == {
        "param:controller.gains.last.kp",
        "param:controller.gains.last.kd",
    }
    # Every column is documented (docs/campaigns.md's table is RESULT_COLUMNS), in the documented order.
    from lss_core.campaign.metrics import RESULT_COLUMNS

    documented = []
    for name, _, _ in RESULT_COLUMNS:
        if name.endswith(":<path>"):
            prefix = name.removesuffix("<path>")
            documented += [prefix + p for p in ("controller.gains.last.kp", "controller.gains.last.kd")]
        else:
            documented.append(name)
    assert pq.read_schema(out / "results.parquet").names == documented
    assert main(["campaign", "run", str(spec), "--out", str(out), "--serial", "--database", str(campaign_db)]) == 0
    assert "7 cases (7 done before, 0 to run)" in capsys.readouterr().out


def test_report_prints_the_best_cases_and_draws_the_figures(write_spec, campaign_db, tmp_path, capsys):
    spec, out = write_spec(GRID), tmp_path / "out"
    assert main(["campaign", "run", str(spec), "--out", str(out), "--serial", "--database", str(campaign_db)]) == 0
    capsys.readouterr()
    assert main(["campaign", "report", str(out), "--metric", "peak_tip_m", "--top", "3"]) == 0
    text = capsys.readouterr().out
    assert "7/7 cases finished, 5 ok, 2 failed" in text
    assert "best 3 by peak_tip_m" in text and "failed cases (2):" in text
    rows = pq.read_table(out / "results.parquet").to_pylist()
    best = min((r for r in rows if r["status"] == "ok"), key=lambda r: r["peak_tip_m"])
    lines = text.splitlines()
    assert lines[lines.index(next(ln for ln in lines if ln.startswith("best 3"))) + 2].split()[0] == best["id"]
    figures = sorted(p.name for p in (out / "figures").glob("*.png"))
    assert "peak_tip_m-heatmap.png" in figures
    assert any(f.startswith("peak_tip_m-vs-0-") for f in figures) and any(
        f.startswith("peak_tip_m-vs-1-") for f in figures
    )
    assert all((out / "figures" / f).stat().st_size > 10_000 for f in figures)


def test_report_of_a_dispersion_draws_histograms(write_spec, campaign_db, tmp_path, capsys):
    body = """\
    campaign:
      plan: plan.yaml
      samples: 4
      variations:
        - path: loads[0].force
          distribution: {kind: uniform, low: 1.0, high: 3.0}
    """
    out = tmp_path / "out"
    assert (
        main(["campaign", "run", str(write_spec(body)), "--out", str(out), "--serial", "--database", str(campaign_db)])
        == 0
    )
    assert main(["campaign", "report", str(out)]) == 0
    assert (out / "figures" / "peak_tip_m-dispersion.png").is_file()
    capsys.readouterr()


def test_errors_name_the_option(write_spec, tmp_path, capsys):
    assert main(["campaign", "run", "no_such_campaign", "--out", str(tmp_path / "x")]) == 2
    assert "no_such_campaign" in capsys.readouterr().err
    assert main(["campaign", "run", str(write_spec(GRID)), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["campaign", "report", str(tmp_path)]) == 2
    assert "campaign.json" in capsys.readouterr().err


def test_ctrl_c_keeps_the_finished_rows_and_a_rerun_finishes(write_spec, campaign_db, tmp_path):
    slow = GRID.replace("[10.0, 50.0, -1.0]", "[10.0, 20.0, 30.0, 40.0, 50.0]")
    plan = Path(__file__).with_name("conftest.py").read_text().split('TINY_PLAN = """\\\n')[1].split('"""')[0]
    spec, out = write_spec(slow, plan=plan.replace("t_end: 0.5", "t_end: 3.0")), tmp_path / "out"
    cmd = [sys.executable, "-m", "lss_cli.main", "campaign", "run", str(spec), "--out", str(out), "--serial"]
    cmd += ["--database", str(campaign_db)]
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=tmp_path)
    try:
        deadline = time.monotonic() + 120
        while not list(out.glob("cases/*/result.json")) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err and "run the same command again" in err
    finished = {json.loads(p.read_text())["id"] for p in out.glob("cases/*/result.json")}
    assert 1 <= len(finished) < 11
    assert {r["id"] for r in pq.read_table(out / "results.parquet").to_pylist()} == finished
    rerun = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert rerun.returncode == 0, rerun.stderr
    assert f"({len(finished)} done before, {11 - len(finished)} to run)" in rerun.stdout
    assert len(pq.read_table(out / "results.parquet")) == 11


@pytest.fixture(autouse=True)
def _no_tty(monkeypatch):
    monkeypatch.setattr(sys.stderr, "isatty", lambda: False, raising=False)
