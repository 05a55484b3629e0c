"""``lss run``'s summary of a run that something changed, as a user makes it from outside (issue 22 items 3, 4
and the smaller ones): a live law switch and a pause are in summary.json and the printed lines, a
free-running run is never "clean run", a stop says the step it stopped at."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

PLAN = """
plan:
  name: c5long
  sequence: c5
  t_end: {t_end}
  loads:
    - {{target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}}
  controller: {{enabled: true, law: pd_consensus}}
"""

_domains = iter(range(161, 181))


class Run:
    def __init__(self, tmp_path: Path, isolated_db, t_end: float, *argv: str):
        tmp_path.mkdir(parents=True, exist_ok=True)
        plan = tmp_path / "c5long.yaml"
        plan.write_text(PLAN.format(t_end=t_end))
        self.out = tmp_path / "run"
        self.env = {
            **os.environ,
            "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
            "ROS_DOMAIN_ID": str(next(_domains)),
            "LSS_DATABASE": str(isolated_db),
        }
        self.env.pop("LSS_RUN_KEY_FILE", None)
        cmd = [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan), "--out", str(self.out)]
        self.proc = subprocess.Popen(
            [*cmd, "--no-plots", "--no-record", *argv],
            env=self.env,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )

    def wait_log(self, pattern: str, timeout: float = 120.0):
        log = self.out / "launch.log"
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            m = re.search(pattern, log.read_text(errors="replace")) if log.is_file() else None
            if m:
                return m
            assert self.proc.poll() is None, f"lss run ended ({self.proc.returncode}) before {pattern!r}"
            time.sleep(0.1)
        raise AssertionError(f"{pattern!r} not in {log} after {timeout} s")

    def lss(self, *argv: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "lss_cli.main", *argv, "--key", str(self.out), "--timeout", "20"],
            env=self.env,
            capture_output=True,
            text=True,
            timeout=60,
        )

    def finish(self, timeout: float = 180.0):
        text, _ = self.proc.communicate(timeout=timeout)
        return self.proc.returncode, text, json.loads((self.out / "summary.json").read_text())

    def close(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
            try:
                self.proc.wait(30)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()


@pytest.fixture()
def lss_run(tmp_path, isolated_db):
    runs = []

    def start(t_end, *argv):
        runs.append(Run(tmp_path / f"r{len(runs)}", isolated_db, t_end, *argv))
        return runs[-1]

    yield start
    for run in runs:
        run.close()


def test_a_live_switch_and_a_pause_are_in_the_summary(lss_run):
    run = lss_run(60.0)
    run.wait_log(r"started controller 5")
    switched = run.lss("controller", "switch", "3", "pd_local")
    assert switched.returncode == 0, switched.stdout + switched.stderr
    assert "signing with the run key" in switched.stderr and "run.key" in switched.stderr
    step = int(re.search(r"from step (\d+)", switched.stdout).group(1))
    paused = run.lss("control", "pause")
    assert paused.returncode == 0, paused.stdout + paused.stderr
    time.sleep(2.5)  # the plant's status says "waiting" at least once (every 1 s)
    resumed = run.lss("control", "resume")
    assert resumed.returncode == 0, resumed.stdout + resumed.stderr
    code, text, summary = run.finish()
    assert code == 0, text
    assert summary["live_switches"] == [{"substructure": 3, "law": "pd_local", "step": step}], text
    assert len(summary["pauses"]) == 1 and summary["pauses"][0]["resumed_at_step"] is not None, text
    assert summary["clean"] is False
    assert f"live switch (not in the plan): controller 3 to pd_local from step {step}" in text
    assert "paused at step" in text and not text.rstrip().endswith("clean run")


def test_a_free_running_run_is_not_called_clean(lss_run):
    run = lss_run(3.0, "--free-running", "2")
    code, text, summary = run.finish()
    assert code == 0, text
    assert summary["mode"] == "free_running" and summary["clean"] is False
    assert "free-running" in text and "used a command older than the step" in text
    assert "clean run" not in text.replace("not a clean lockstep run", "")


@pytest.mark.parametrize("node", ["manager", "plant"])
def test_a_stop_says_the_step_it_stopped_at(lss_run, node):
    run = lss_run(60.0)
    run.wait_log(r"started controller 5")
    time.sleep(1.0)
    stopped = run.lss("control", "stop", "--node", node)
    assert stopped.returncode == 0, stopped.stdout + stopped.stderr
    code, text, summary = run.finish()
    assert "the plant is gone" not in text, text
    assert summary["stopped_at_step"] is not None and summary["stopped_at_step"] < 6000, text
    assert f"stopped at step {summary['stopped_at_step']} of 6000" in text
    assert summary["clean"] is False and "clean run" not in text.replace("not a clean", "")
    assert code == 0, text
