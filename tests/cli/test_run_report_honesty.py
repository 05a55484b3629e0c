"""lss run's summary says what ran and what changed the run (issue 22 items 3, 4, 9 and the smaller ones).

Without a graph: :func:`lss_cli.run_report.report` is given the manager's summary.json and a monitor that
saw what a real one records (its parsing of /diagnostics and /rosout is tested below on messages as the
nodes send them).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from types import SimpleNamespace

import pytest

PLAN = """
plan:
  name: c5short
  sequence: c5
  t_end: 2.0
  controller: {enabled: true, law: pd_consensus}
"""


class FakeMonitor:
    """What lss run's GraphMonitor hands the report."""

    def __init__(self, counters=None, plant=None, switches=(), pauses=(), plant_end=None):
        self._counters = dict(counters or {})
        self.plant = dict(plant or {})
        self.lost_events = {}
        self.ever_lost = set()
        self.t = None
        self.stage = 0
        self.switches = list(switches)
        self.pauses = list(pauses)
        self.plant_end = plant_end

    def counters(self):
        return dict(self._counters)

    def per_substructure(self):
        return {}


def _args(**kw):
    from lss_cli.run_options import parse_deploy

    base = {"deploy": parse_deploy("process"), "no_record": True, "no_plots": True, "free_running": None}
    base.update(kw)
    return argparse.Namespace(**base)


def _plan(tmp_path):
    from lss_core.plan import load_plan

    path = tmp_path / "c5short.yaml"
    path.write_text(PLAN)
    return load_plan(str(path), sequences=lambda name: ["truss_bay13"] * 5)


def _manager_summary(path: Path, last_step: int = 200, **extra):
    data = {
        "plan": "c5short",
        "stages": 5,
        "types": ["truss_bay13"] * 5,
        "stage_start_times_s": [0.0] * 5,
        "settling_times_s": [None] * 5,
        "peak_control_force_n": 1.0,
        "peak_y_m": 0.01,
        "steps": last_step,
        "t_end_s": last_step * 0.01,
        "h_s": 0.01,
        "deploy": "process",
        "swaps": [],
        "end_code": 0,
        "end_reason": "end of plan",
    }
    data.update(extra)
    path.write_text(json.dumps(data))


def _report(tmp_path, capsys, monitor, code=0, args=None, **summary):
    from lss_cli.run_report import report

    _manager_summary(tmp_path / "summary.json", **summary)
    exit_code = report(
        args or _args(),
        _plan(tmp_path),
        tmp_path,
        tmp_path / "bag",
        tmp_path / "summary.json",
        code,
        [],
        monitor,
        2.0,
        "",
    )
    return exit_code, capsys.readouterr().out, json.loads((tmp_path / "summary.json").read_text())


COUNTERS = {"timeouts": 0, "rejected_stale": 0, "steps": 200}


# ------------------------------------------------------------------ item 3: free-running


def test_a_free_running_run_counts_steps_on_old_commands_and_is_never_called_clean(tmp_path, capsys):
    monitor = FakeMonitor({**COUNTERS, "rejected_stale": 40}, plant={"stale_command_steps": "150", "steps": "200"})
    code, text, summary = _report(tmp_path, capsys, monitor, args=_args(free_running=2.0))
    assert "clean run" not in text.replace("not a clean", "")
    assert "150 of 200 steps used a command older than the step" in text
    assert summary["mode"] == "free_running" and summary["clean"] is False
    assert summary["stale_command_steps"] == 150
    assert code == 0  # nothing failed: the mode asked for does what it says


def test_a_free_running_run_without_the_plants_count_says_it_is_unknown(tmp_path, capsys):
    _code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS), args=_args(free_running=2.0))
    assert "clean run" not in text.replace("not a clean", "")
    assert "free-running" in text and "unknown" in text
    assert summary["stale_command_steps"] is None and summary["clean"] is False


def test_a_lockstep_run_is_still_clean(tmp_path, capsys):
    code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS))
    assert code == 0 and summary["clean"] is True and summary["mode"] == "lockstep"
    assert text.rstrip().endswith("clean run")


# ------------------------------------------------------------------ item 4: live switches and pauses


def test_a_live_switch_is_in_the_summary_and_the_run_says_it_was_changed(tmp_path, capsys):
    switch = {"substructure": 3, "law": "lqr", "step": 120}
    _code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS, switches=[switch]))
    assert summary["live_switches"] == [switch]
    assert summary["clean"] is False  # not the plan's offline loop any more
    assert "live switch" in text and "controller 3 to lqr from step 120" in text
    assert not text.rstrip().endswith("clean run")


def test_a_scripted_swap_is_not_a_live_switch(tmp_path, capsys):
    swap = {"t": 1.2, "substructure": 3, "law": "lqr", "params": {}, "step": 120, "ok": True, "message": "x"}
    switch = {"substructure": 3, "law": "lqr", "step": 120}
    code, _text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS, switches=[switch]), swaps=[swap])
    assert summary["live_switches"] == [] and code == 0 and summary["clean"] is True


def test_a_pause_is_in_the_summary_and_the_printed_lines(tmp_path, capsys):
    pause = {"step": 50, "resumed_at_step": 50, "wall_s": 3.2}
    _code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS, pauses=[pause]))
    assert summary["pauses"] == [pause]
    assert "paused at step 50" in text


# ------------------------------------------------------------------ smaller: stops


def test_a_manager_stop_says_stopped_at_step_k_not_clean(tmp_path, capsys):
    _code, text, summary = _report(
        tmp_path, capsys, FakeMonitor(COUNTERS), last_step=16, end_reason="stopped by request"
    )
    assert "stopped at step 16 of 200" in text
    assert "clean run" not in text.replace("not a clean", "")
    assert summary["stopped_at_step"] == 16 and summary["clean"] is False


def test_a_plant_stop_is_not_the_plant_is_gone(tmp_path, capsys):
    monitor = FakeMonitor(COUNTERS, plant_end="stopped by request at step 30")
    _code, text, summary = _report(
        tmp_path, capsys, monitor, code=1, last_step=30, end_code=1, end_reason="the plant is gone"
    )
    assert "the plant is gone" not in text
    assert "stopped at step 30 of 200" in text
    assert summary["stopped_at_step"] == 30 and summary["failures"] == []


# ------------------------------------------------------------------ item 9: the deployment that ran


def test_the_summary_names_the_hosts_that_ran_not_the_ones_asked(tmp_path, capsys):
    from lss_cli.run_options import parse_deploy

    _code, text, summary = _report(
        tmp_path, capsys, FakeMonitor(COUNTERS), args=_args(deploy=parse_deploy("hosts:9")), deploy="hosts:5"
    )
    first = text.splitlines()[0]
    assert "(hosts:5" in first and "asked for hosts:9" in first
    assert summary["deploy"] == "hosts:5" and summary["deploy_asked"] == "hosts:9"


# ------------------------------------------------------------------ the monitor's parsing


def _status(message, values=None, hardware_id="lss_plant"):
    kv = [SimpleNamespace(key=k, value=str(v)) for k, v in (values or {}).items()]
    return SimpleNamespace(status=[SimpleNamespace(hardware_id=hardware_id, message=message, values=kv)])


def _monitor():
    import io

    from lss_cli.run_monitor import GraphMonitor

    return GraphMonitor(0, 5, stream=io.StringIO(), start=False, t_end=2.0)


def test_the_monitor_sees_a_live_switch_in_a_controllers_log():
    m = _monitor()
    m.on_rosout(SimpleNamespace(name="lss.controller_3", msg="controller 3: lqr from step 120"))
    m.on_rosout(SimpleNamespace(name="lss.plant", msg="controller 3: lqr from step 999"))  # not a controller
    assert m.switches == [{"substructure": 3, "law": "lqr", "step": 120}]


def test_the_monitor_sees_a_pause_from_the_plants_status():
    m = _monitor()
    m.on_diagnostics(_status("running", {"step": 40, "t": 0.4}))
    m.on_diagnostics(_status("waiting", {"step": 50, "t": 0.5}))
    m.on_diagnostics(_status("waiting", {"step": 50, "t": 0.5}))
    m.on_diagnostics(_status("running", {"step": 60, "t": 0.6}))
    assert [p["step"] for p in m.pauses] == [50] and m.pauses[0]["resumed_at_step"] == 50


def test_the_monitor_sees_a_pause_the_plant_announces():
    m = _monitor()
    m.on_diagnostics(_status("running", {"step": 40, "t": 0.4}))
    m.on_diagnostics(_status("paused at step 41", {"step": 41, "t": 0.41}))
    m.on_diagnostics(_status("paused", {"step": 41, "t": 0.41}))
    m.on_diagnostics(_status("resumed at step 41", {"step": 41, "t": 0.41}))
    assert [(p["step"], p["resumed_at_step"]) for p in m.pauses] == [(41, 41)]


def test_the_monitor_keeps_the_plants_end_message():
    m = _monitor()
    m.on_diagnostics(_status("stopped by request at step 30", {"step": 30, "t": 0.3}))
    m.on_diagnostics(_status("finished", {"step": 30, "t": 0.3}))
    assert m.plant_end == "stopped by request at step 30"


def test_the_live_line_shows_t_end_and_the_time_left():
    m = _monitor()
    m.t = 0.5
    line = " ".join(m.status_line(now=m.t0 + 1.0).split())
    assert "t = 0.50 / 2 s" in line
    assert "left" in line and "1.5 s" in line  # 1.5 simulated s at 0.5 s per wall s: 3 s of wall time left
    assert "3 s left" in line or "0:03 left" in line


@pytest.mark.parametrize("t", [None, 0.0])
def test_the_live_line_without_progress_shows_no_time_left(t):
    m = _monitor()
    m.t = t
    assert "left" not in m.status_line(now=m.t0 + 1.0)


# ------------------------------------------------------------------ issue 21: rejected traffic is an attack


def test_forged_messages_are_reported_as_an_attack_with_the_timeouts_that_came_with_it(tmp_path, capsys):
    counters = {**COUNTERS, "timeouts": 3, "rejected_unauthenticated": 120}
    plant = {"rejected_unauthenticated_3": "100", "rejected_unauthenticated_0": "20", "foreign_writers": "-"}
    monitor = FakeMonitor(counters, plant=plant)
    monitor.lost_events, monitor.ever_lost = {3: 1}, {3}
    monitor.foreign_writers = {"/lss/plant/step"}
    code, text, summary = _report(tmp_path, capsys, monitor)
    assert code == 1
    assert summary["attack"] == {
        "rejected_unauthenticated": 120,
        "rejected_per_channel": {"control topic 3": 100, "host batches": 20},
        "foreign_writers": ["/lss/plant/step"],
        "forged_diagnostics": 0,  # none of the plant's statuses on /diagnostics was forged
    }
    attack = [line for line in text.splitlines() if "under attack" in line]
    assert len(attack) == 1 and "120 forged messages refused" in attack[0] and "/lss/plant/step" in attack[0]
    assert "3 command timeouts during an attack" in text
    assert "lost controllers during an attack" in text


def test_forged_messages_the_manager_refused_are_an_attack_too(tmp_path, capsys):
    """Forged host announcements reach only the manager (not the plant): its summary's counts are the attack."""
    refused = {"controller-host announcements": 5000, "answers to its requests": 3, "plant steps": 0}
    code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS), refused_by_manager=refused)
    assert code == 1 and summary["clean"] is False
    assert summary["attack"]["rejected_unauthenticated"] == 5003
    assert summary["attack"]["rejected_per_channel"] == {
        "answers to its requests (manager)": 3,
        "controller-host announcements (manager)": 5000,
    }
    attack = [line for line in text.splitlines() if "under attack" in line]
    assert len(attack) == 1 and "5003 forged messages refused" in attack[0], text
    assert "controller-host announcements (manager): 5000" in attack[0]


def test_a_manager_that_refused_nothing_reports_no_attack(tmp_path, capsys):
    code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS), refused_by_manager={"plant steps": 0})
    assert code == 0 and summary["attack"] is None and "attack" not in text


def test_a_run_without_forged_messages_has_no_attack(tmp_path, capsys):
    code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS))
    assert code == 0 and summary["attack"] is None and "attack" not in text


def test_the_monitor_keeps_every_foreign_writer_it_was_told_of():
    m = _monitor()
    m.on_diagnostics(_status("running", {"step": 1, "t": 0.01, "foreign_writers": "/lss/plant/step"}))
    m.on_diagnostics(_status("running", {"step": 2, "t": 0.02, "foreign_writers": "-"}))
    m.on_diagnostics(_status("running", {"step": 3, "t": 0.03, "foreign_writers": "/lss/assembly_state"}))
    assert m.foreign_writers == {"/lss/plant/step", "/lss/assembly_state"}


# ------------------------------------------------------------------ item 5: what the run's recorder missed


def test_messages_the_runs_recorder_missed_are_a_degradation(tmp_path, capsys, monkeypatch):
    import yaml

    from lss_bag.gaps import MISSING_KEY, StepLedger, report_yaml
    from lss_cli import run_report

    ledger = StepLedger()
    for k in range(100):
        ledger.observe_plant_step(k, 5)
        if k != 50:
            ledger.observe("/lss/plant/step", k)
    bag = tmp_path / "bag"
    bag.mkdir()
    meta = {"rosbag2_bagfile_information": {"custom_data": {MISSING_KEY: report_yaml(ledger.report())}}}
    (bag / "metadata.yaml").write_text(yaml.safe_dump(meta))
    monkeypatch.setattr(run_report, "bag_state", lambda bag: None)
    code, text, summary = _report(tmp_path, capsys, FakeMonitor(COUNTERS), args=_args(no_record=False))
    assert code == 1 and summary["bag_missing_messages"] == 1
    assert "the bag misses 1 message" in text and "lss bag info" in text
