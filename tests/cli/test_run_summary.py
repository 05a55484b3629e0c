"""The summary of ``lss run`` states every degradation, and the exit code says whether the run was clean.

Also: ``steps`` is the number of integration steps, t_end / h, as ``lss simulate`` counts.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

PLAN = """
plan:
  name: c5short
  sequence: c5
  t_end: {t_end}
  loads:
    - {{target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}}
  controller: {{enabled: true, law: pd_consensus}}
"""

_domains = iter(range(111, 121))


def _log_has(path: Path, pattern: str):
    return re.search(pattern, path.read_text(errors="replace")) if path.is_file() else None


def _wait_for(path: Path, pattern: str, proc, timeout: float):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = _log_has(path, pattern)
        if m:
            return m
        assert proc.poll() is None, f"lss run ended ({proc.returncode}) before {pattern!r}"
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(0.2)
    raise AssertionError(f"{pattern!r} not in {path} after {timeout} s")


@pytest.fixture()
def lss_run(tmp_path, isolated_db):
    """Start ``lss run`` on a plan of c5 with the given t_end; every process is ended at teardown."""
    started = []

    def start(t_end: float, *argv: str):
        plan = tmp_path / "c5short.yaml"
        plan.write_text(PLAN.format(t_end=t_end))
        out = tmp_path / "run"
        env = {
            **os.environ,
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(next(_domains)),
            "LSS_DATABASE": str(isolated_db),
        }
        proc = subprocess.Popen(
            [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan), "--out", str(out), "--no-plots", *argv],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        started.append(proc)
        return proc, out

    yield start
    for proc in started:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGINT)  # lss run ends its graph (and the launcher dies with it)
            try:
                proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()


def test_a_clean_run_exits_0_and_counts_t_end_over_h_steps(lss_run):
    proc, out = lss_run(2.0, "--no-record")
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 0, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["steps"] == 200  # t_end / h, as `lss simulate` reports (t = 0 .. 2 s: 201 samples)
    assert "200 steps" in text
    assert summary["clean"] is True and summary["exit_code"] == 0
    assert summary["degradations"] == [] and summary["failures"] == []
    assert summary["timeouts"] == 0 and summary["lost_controllers"] == []
    assert "clean run" in text


def test_a_killed_controller_makes_the_run_not_clean(lss_run):
    proc, out = lss_run(8.0, "--no-record", "--command-timeout", "0.2")
    m = _wait_for(out / "launch.log", r"started controller 3 \(pid (\d+)\)", proc, 120)
    _wait_for(out / "launch.log", r"started controller 5", proc, 60)
    os.kill(int(m.group(1)), signal.SIGKILL)
    text, _ = proc.communicate(timeout=180)
    assert proc.returncode == 1, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["clean"] is False and summary["exit_code"] == 1
    assert summary["lost_controllers"] == [3]
    assert summary["lost_per_substructure"] == {"3": 1}
    assert summary["timeouts"] >= 1
    assert any("lost controllers" in d and "3" in d for d in summary["degradations"])
    assert "DEGRADED" in text and "timeouts" in text


TWO_STAGES = """
plan:
  name: two
  t_end: 4.0
  stages:
    - {type: truss_bay13, start: 0.0}
    - {type: truss_bay13, start: 1.0}
  controller: {enabled: true, law: pd_consensus}
"""


def test_a_killed_recorder_says_the_bag_is_incomplete_and_what_to_run(lss_run, tmp_path):
    plan = tmp_path / "two.yaml"
    plan.write_text(TWO_STAGES)
    proc, out = lss_run(4.0, "--plan", str(plan))
    m = _wait_for(out / "launch.log", r"\[(recorder-\d+)\]: process started with pid \[(\d+)\]", proc, 60)
    _wait_for(out / "launch.log", r"stage 1 ended at t = ", proc, 120)  # steps are being recorded
    os.kill(int(m.group(2)), signal.SIGKILL)
    text, _ = proc.communicate(timeout=180)
    assert proc.returncode == 1, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary.get("bag_complete") is False and summary["clean"] is False, text
    assert any("lss bag reindex" in d for d in summary["degradations"])
    assert "lss bag reindex" in text and "incomplete" in text


# ------------------------------------------------------------------ without a graph


class FakeMonitor:
    def __init__(self, counters=None, lost=None, t=None, stage=0):
        self._counters = counters or {}
        self.lost_events = lost or {}
        self.ever_lost = set(self.lost_events)
        self.t = t
        self.stage = stage
        self.plant = {}  # the plant's last diagnostics values

    def counters(self):
        return dict(self._counters)

    def per_substructure(self):
        return {}


def _args(**kw):
    import argparse

    from lss_cli.run_options import parse_deploy

    base = {"deploy": parse_deploy("process"), "no_record": True, "no_plots": True, "free_running": None}
    base.update(kw)
    return argparse.Namespace(**base)


def _plan(tmp_path):
    from lss_core.plan import load_plan

    path = tmp_path / "c5short.yaml"
    path.write_text(PLAN.format(t_end=2.0))
    return load_plan(str(path), sequences=lambda name: ["truss_bay13"] * 5)


def _manager_summary(path: Path, last_step: int = 200):
    path.write_text(
        json.dumps(
            {
                "plan": "c5short",
                "stages": 5,
                "types": ["truss_bay13"] * 5,
                "stage_start_times_s": [0.0] * 5,
                "settling_times_s": [None] * 5,
                "peak_control_force_n": 1.0,
                "peak_control_force_per_substructure_n": {},
                "peak_y_m": 0.01,
                "steps": last_step,  # integration steps, t_end / h
                "t_end_s": last_step * 0.01,
                "h_s": 0.01,
            }
        )
    )


def test_rejections_and_timeouts_per_substructure_are_in_the_summary(tmp_path, capsys):
    from lss_cli.run_report import report as _report

    out = tmp_path
    _manager_summary(out / "summary.json")
    counters = {"timeouts": 7, "rejected_nonfinite": 2, "rejected_stale": 1, "rejected_future": 0, "steps": 200}
    code = _report(
        _args(), _plan(tmp_path), out, out / "bag", out / "summary.json", 0, [], FakeMonitor(counters, {2: 3}), 2.0, ""
    )
    text = capsys.readouterr().out
    summary = json.loads((out / "summary.json").read_text())
    assert code == 1 and summary["clean"] is False
    assert summary["steps"] == 200  # t_end / h
    assert summary["timeouts"] == 7 and summary["lost_per_substructure"] == {"2": 3}
    assert summary["rejected"]["rejected_nonfinite"] == 2
    assert "3 commands rejected (nonfinite 2, stale 1)" in text
    assert "7 command timeouts" in text and "2: lost 3x" in text


def test_a_full_disk_is_named_when_the_summary_was_not_written(tmp_path, capsys, monkeypatch):
    from lss_cli import run_report

    (tmp_path / "summary.json.tmp").write_bytes(b"")  # what the manager leaves on a full disk
    (tmp_path / "launch.log").write_text("[plant-1] OSError: [Errno 28] No space left on device\n")
    monkeypatch.setattr(run_report, "_free_bytes", lambda path: 0)
    code = run_report.report(
        _args(), _plan(tmp_path), tmp_path, tmp_path / "bag", tmp_path / "summary.json", 0, [], FakeMonitor(), 1.0, ""
    )
    text = capsys.readouterr().out
    assert code == 1
    assert "full" in text and "No space left on device" in text


def test_the_plant_counters_come_from_the_managers_summary_when_the_monitor_heard_nothing(tmp_path, capsys):
    """A short run can end before lss run's monitor matched the plant's volatile /diagnostics."""
    from lss_cli.run_report import report as _report

    out = tmp_path
    _manager_summary(out / "summary.json")
    summary = json.loads((out / "summary.json").read_text())
    summary["plant_status"] = {"timeouts": "0", "rejected_stale": "0", "steps": "200", "lost_controllers": "-"}
    (out / "summary.json").write_text(json.dumps(summary))
    code = _report(_args(), _plan(tmp_path), out, out / "bag", out / "summary.json", 0, [], FakeMonitor(), 2.0, "")
    written = json.loads((out / "summary.json").read_text())
    assert code == 0 and written["clean"] is True, capsys.readouterr().out
    assert "no diagnostics" not in capsys.readouterr().out
