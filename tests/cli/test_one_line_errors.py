"""Errors of the command line are one line (and a hint), never a traceback nor the whole usage;
Ctrl-C is never a success (issue 22 item 8)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest


@pytest.mark.parametrize(
    "argv",
    [
        ["run", "--no-such-option"],
        ["plot"],  # SOURCE missing
        ["bag", "record", "--compression", "lz9"],
        ["nosuchverb"],
        ["control", "jump"],
    ],
)
def test_an_argparse_error_is_one_line_and_a_hint(argv, capsys):
    from lss_cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert err[0].startswith("lss") and "error:" in err[0]
    assert "--help" in err[0]
    assert "usage:" not in err[0]


def test_plot_out_an_existing_file_is_an_error_not_a_traceback(tmp_path, capsys):
    from lss_cli.main import main

    existing = tmp_path / "figures.png"
    existing.write_bytes(b"x")
    (tmp_path / "run").mkdir()
    (tmp_path / "run" / "summary.json").write_text(json.dumps({"plan": "x"}))
    code = main(["plot", str(tmp_path / "run"), "--out", str(existing)])
    err = capsys.readouterr().err
    assert code == 2
    assert "Traceback" not in err and "--out" in err and str(existing) in err
    assert len(err.strip().splitlines()) == 1


def test_the_plots_of_lss_run_interrupted_are_not_a_clean_exit(tmp_path, monkeypatch, capsys):
    """lss run plots after a clean run; a Ctrl-C while it plots is the exit status 130, not 0."""
    import argparse

    from lss_cli import main as lss_main
    from lss_cli import run_report
    from lss_cli.run_options import parse_deploy
    from lss_core.plan import load_plan

    plan_file = tmp_path / "p.yaml"
    plan_file.write_text("plan:\n  name: p\n  sequence: c5\n  t_end: 2.0\n  controller: {enabled: true}\n")
    plan = load_plan(str(plan_file), sequences=lambda name: ["truss_bay13"] * 5)
    (tmp_path / "summary.json").write_text(
        json.dumps({"plan": "p", "stages": 5, "steps": 200, "t_end_s": 2.0, "h_s": 0.01, "deploy": "process"})
    )
    monkeypatch.setattr(run_report, "bag_state", lambda bag: None)

    # What `lss plot` returns on Ctrl-C (lss_cli.main: "lss plot: interrupted", 130).
    monkeypatch.setattr(lss_main, "main", lambda argv: 130)
    args = argparse.Namespace(deploy=parse_deploy("process"), no_record=False, no_plots=False, free_running=None)

    class Monitor:
        plant, lost_events, ever_lost, t, stage = {"steps": "200"}, {}, set(), None, 0

        def counters(self):
            return {"timeouts": 0, "steps": 200}

        def per_substructure(self):
            return {}

    code = run_report.report(
        args, plan, tmp_path, tmp_path / "bag", tmp_path / "summary.json", 0, [], Monitor(), 1.0, ""
    )
    assert code == 130
    assert "interrupted" in capsys.readouterr().out


def test_ctrl_c_while_lss_plot_draws_exits_130(tmp_path):
    """A real lss plot, SIGINT once it has written its first figure."""
    run = tmp_path / "run"
    run.mkdir()
    npz = tmp_path / "r.npz"
    env = {**os.environ, "LSS_DATABASE": str(tmp_path / "db.sqlite")}
    subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "simulate", "--plan", "c5", "--t-end", "1", "--out", str(npz)],
        env=env,
        check=True,
        capture_output=True,
        timeout=300,
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "lss_cli.main", "plot", str(npz), "--out", str(tmp_path / "plots")],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    end = time.monotonic() + 120
    while time.monotonic() < end and not any((tmp_path / "plots").glob("*.png")):
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT), (proc.returncode, out, err)
    assert "Traceback" not in err
