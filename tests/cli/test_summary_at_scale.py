"""The printed summaries of ``lss run`` and ``lss simulate`` condense per-substructure lists above 20
substructures, and the files keep every value (issue 23 item 6).

Without a graph: :func:`lss_cli.run_report.report` is given a manager's summary.json of 1000
substructures; :func:`lss_cli.simulate.summary_text` a result of 1000 stages.
"""

from __future__ import annotations

import argparse
import json
import math
from types import SimpleNamespace

import numpy as np
import pytest

from lss_cli.summary_lists import (
    LIST_MAX,
    index_ranges,
    lost_events_text,
    numbers_text,
    settling_times_text,
    start_times_text,
)

N = 1000
H = 0.01


class Monitor:
    """What lss run's GraphMonitor hands the report: 500 controllers lost once, one twice."""

    def __init__(self):
        self._counters = {"timeouts": 1234, "steps": 100}
        self.plant = {}
        self.lost_events = {**{i: 1 for i in range(1, 501)}, 777: 2}
        self.ever_lost = set(range(1, 501)) | {777}
        self.t = None
        self.stage = 0
        self.switches = []
        self.pauses = []
        self.plant_end = None

    def counters(self):
        return dict(self._counters)

    def per_substructure(self):
        return {}


def _plan(tmp_path, stage_end: bool):
    from lss_core.plan import load_plan

    rule = "  stage_end: {rule: settled, threshold: 1.0e-3, hold: 0.5, min_duration: 0.1, max_duration: 60.0}\n"
    path = tmp_path / "km.yaml"
    path.write_text(
        "plan:\n  name: km\n  sequence: km\n  t_end: 1.0\n"
        + ("  stage_interval: 0.0\n" if not stage_end else rule)
        + "  controller: {enabled: true, law: pd_consensus}\n"
    )
    return load_plan(str(path), sequences=lambda name: ["truss_bay13"] * N)


def _settling():
    values = [0.01 * ((7 * i) % 500) for i in range(N)]  # 0 .. 4.99 s, the largest at several stages
    values[41] = 9.5  # the slowest
    values[42] = 9.25
    for i in (3, 4, 5, 999):
        values[i] = None
    return values


def _report(tmp_path, capsys, stage_end=True):
    from lss_cli.run_options import parse_deploy
    from lss_cli.run_report import report

    starts = [round(0.1 * i, 10) for i in range(N)]
    summary = {
        "plan": "km",
        "stages": N,
        "types": ["truss_bay13"] * N,
        "stage_start_times_s": starts,
        "settling_times_s": _settling(),
        "peak_control_force_n": 1.0,
        "peak_y_m": 0.01,
        "steps": 100,
        "t_end_s": 1.0,
        "h_s": H,
        "deploy": "hosts:2",
        "swaps": [],
        "end_code": 0,
        "end_reason": "end of plan",
    }
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    args = argparse.Namespace(
        deploy=parse_deploy("hosts:2"), no_record=True, no_plots=True, free_running=None, started_at=None
    )
    code = report(
        args,
        _plan(tmp_path, stage_end),
        tmp_path,
        tmp_path / "bag",
        tmp_path / "summary.json",
        0,
        [],
        Monitor(),
        2.0,
        "",
    )
    return code, capsys.readouterr().out, json.loads((tmp_path / "summary.json").read_text()), summary


def test_the_run_summary_of_1000_substructures_is_a_few_short_lines(tmp_path, capsys):
    _code, text, written, given = _report(tmp_path, capsys)
    lines = text.splitlines()
    assert max(len(line) for line in lines) < 400, max(lines, key=len)
    starts = next(line for line in lines if "stage start times" in line)
    assert "1000 stages from 0 to 99.9, one every 0.1 s" in starts and "summary.json" in starts
    settle = next(line for line in lines if "settling times" in line)
    assert "996 of 1000 stages settled" in settle
    assert "slowest: S42 9.50, S43 9.25" in settle  # 1-based substructure numbers
    assert "not settled: S4-S6, S1000" in settle
    assert "median" in settle and "0.00 .. 9.50" in settle
    # the degradations name the lost controllers as ranges, each counted
    assert "lost controllers (substituted by the timeout policy): 1-500, 777 (501 in all)" in text
    assert "(controllers 1-500: lost 1x each; 777: lost 2x)" in text
    # the file keeps every value
    assert written["stage_start_times_s"] == given["stage_start_times_s"]
    assert written["settling_times_s"] == given["settling_times_s"]
    assert written["lost_controllers"] == sorted(set(range(1, 501)) | {777})
    assert len(written["lost_per_substructure"]) == 501


def test_without_a_stage_end_rule_the_settling_line_says_nothing_was_measured(tmp_path, capsys):
    _code, text, _written, _given = _report(tmp_path, capsys, stage_end=False)
    settle = next(line for line in text.splitlines() if "settling times" in line)
    assert "not measured (no stage_end rule)" in settle


def test_short_lists_are_printed_in_full_as_before():
    assert start_times_text([0.0, 5.01, 13.98]) == "0, 5.01, 13.98"
    assert settling_times_text([0.0, 6.96, None, math.nan]) == "0.00, 6.96, -, -"
    assert lost_events_text({3: 1, 9: 2}) == "3: lost 1x, 9: lost 2x"
    assert numbers_text([5, 3]) == "3, 5"
    values = [float(i) for i in range(LIST_MAX)]
    assert start_times_text(values).count(",") == LIST_MAX - 1
    assert "stages from" in start_times_text([*values, 20.0])


@pytest.mark.parametrize(
    ("indices", "text"),
    [([], ""), ([4], "4"), ([1, 2, 3, 7, 9, 10], "1-3, 7, 9-10"), ([10, 9, 9, 1], "1, 9-10")],
)
def test_index_ranges(indices, text):
    assert index_ranges(indices) == text


def test_start_times_that_are_not_evenly_spaced_give_the_range_of_the_gaps():
    starts = [0.0] * 10 + [1.0 + 0.5 * i for i in range(20)]
    text = start_times_text(starts)
    assert "30 stages from 0 to 10.5, 0 .. 1 s apart (10 at t = 0)" in text
    assert start_times_text([0.0] * 1000).startswith("all 1000 at t = 0")


def test_the_simulate_summary_condenses_the_same_lists(tmp_path):
    from lss_cli.simulate import summary_text

    plan = _plan(tmp_path, stage_end=True)
    steps = 100
    settling = np.array([math.nan if s is None else s for s in _settling()])
    result = SimpleNamespace(
        t=np.arange(steps + 1) * H,
        tip_z=np.zeros((steps + 1, N)),
        u=np.zeros((steps + 1, N)),
        constraint_residual=np.zeros(steps + 1),
        stage_start_step=np.arange(N) * 10,
        settling_time=settling,
        meta={"stages_assembled": N},
    )
    text = summary_text(plan, "mdma", result, 1.0, tmp_path / "km.npz")
    assert max(len(line) for line in text.splitlines()) < 400
    assert "1000 stages from 0 to 99.9, one every 0.1 s; every value in km.npz" in text
    assert "slowest: S42 9.50, S43 9.25" in text and "not settled: S4-S6, S1000" in text


def test_a_run_stopped_before_step_0_says_how_far_its_start_up_got(tmp_path, capsys):
    from lss_cli.run_options import parse_deploy
    from lss_cli.run_report import report

    monitor = Monitor()
    monitor.lost_events, monitor.ever_lost = {}, set()
    monitor.startup_progress = "412 of 1000 controllers up after 8.2 s"
    args = argparse.Namespace(
        deploy=parse_deploy("hosts:2"), no_record=True, no_plots=True, free_running=None, started_at=None
    )
    code = report(
        args, _plan(tmp_path, False), tmp_path, tmp_path / "bag", tmp_path / "summary.json", 0, [2], monitor, 9.0, ""
    )
    text = capsys.readouterr().out
    assert code == 128 + 2
    assert "start-up did not reach step 0: 412 of 1000 controllers up after 8.2 s" in text
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["startup_progress"] == monitor.startup_progress and written["partial"] is True


def test_a_run_slower_than_real_time_prints_its_factor_not_zero(tmp_path, capsys):
    _code, text, written, _given = _report(tmp_path, capsys)  # t_end 1 s in a wall of 2 s
    assert written["real_time_factor"] == 0.5 and "real-time factor 0.5," in text
    from lss_cli.run_report import _speed

    assert [_speed(x) for x in (3.94, 1.0, 0.048, 0.0)] == ["3.9", "1.0", "0.048", "0.0"]


def test_forged_diagnostics_the_monitor_dropped_are_an_attack_and_the_run_is_not_clean(tmp_path, capsys):
    from lss_cli.run_options import parse_deploy
    from lss_cli.run_report import report

    monitor = Monitor()
    monitor._counters = {"timeouts": 0, "steps": 100}
    monitor.lost_events, monitor.ever_lost = {}, set()
    monitor.forged_diagnostics = 7
    (tmp_path / "summary.json").write_text(
        json.dumps({"plan": "km", "stages": 3, "t_end_s": 1.0, "h_s": H, "deploy": "hosts:2", "swaps": []})
    )
    args = argparse.Namespace(
        deploy=parse_deploy("hosts:2"), no_record=True, no_plots=True, free_running=None, started_at=None
    )
    code = report(args, _plan(tmp_path, False), tmp_path, tmp_path / "bag", tmp_path / "summary.json", 0, [],
                  monitor, 2.0, "")  # fmt: skip
    text = capsys.readouterr().out
    written = json.loads((tmp_path / "summary.json").read_text())
    assert code == 1 and written["clean"] is False
    assert written["forged_diagnostics"] == 7 and written["attack"]["forged_diagnostics"] == 7
    assert "7 forged /diagnostics statuses of the plant dropped" in text


def test_the_monitor_counts_each_controller_of_one_line_for_many_lost_at_a_step():
    """The plant says once per step which controllers it newly lost ("controllers 501-1000"): the monitor
    counts a loss for each of them, as for a line of one ("controller 3")."""
    import io

    from lss_cli.run_monitor import GraphMonitor

    m = GraphMonitor(0, 1000, stream=io.StringIO(), start=False, t_end=1.0)
    m.on_plant_status("no command from controllers 501-503,900 for step 217 after 1.000 s: hold_last", {})
    m.on_plant_status("no command from controller 3 for step 300 after 1.000 s: hold_last", {})
    m.on_plant_status("no command from controllers 502 for step 400 after 1.000 s: zero", {})
    assert m.lost_events == {501: 1, 502: 2, 503: 1, 900: 1, 3: 1}
    assert m.ever_lost == {3, 501, 502, 503, 900}


def test_an_interrupted_run_that_stepped_reports_its_start_up_from_the_plant_status(tmp_path, capsys):
    """No manager's summary (SIGINT in the middle of the run): the start-up is the plant's step-1 time that
    its status carries (lockstep_wall_time, epoch s), less lss run's start; it used to print "- s"."""
    from lss_cli.run_options import parse_deploy
    from lss_cli.run_report import report

    monitor = Monitor()
    monitor.lost_events, monitor.ever_lost = {}, set()
    monitor.t, monitor.stage = 0.37, N
    monitor.plant = {"step": "37", "t": "0.37", "steps_per_s": "51.0", "lockstep_wall_time": "1000055.250000"}
    args = argparse.Namespace(
        deploy=parse_deploy("hosts:2"), no_record=True, no_plots=True, free_running=None, started_at=1000000.0
    )
    code = report(
        args, _plan(tmp_path, False), tmp_path, tmp_path / "bag", tmp_path / "summary.json", 0, [2], monitor, 60.0, ""
    )
    text = capsys.readouterr().out
    written = json.loads((tmp_path / "summary.json").read_text())
    assert code == 128 + 2 and written["partial"] is True
    assert written["startup_s"] == pytest.approx(55.25)
    assert "start-up to step 0 55.25 s, 51 steps/s after start-up" in text
    assert "start-up did not reach step 0" not in text


def test_an_interrupted_run_before_step_1_still_says_no_start_up_time(tmp_path, capsys):
    from lss_cli.run_options import parse_deploy
    from lss_cli.run_report import report

    monitor = Monitor()
    monitor.lost_events, monitor.ever_lost = {}, set()
    monitor.plant = {"step": "0", "t": "0", "lockstep_wall_time": "-"}
    args = argparse.Namespace(
        deploy=parse_deploy("hosts:2"), no_record=True, no_plots=True, free_running=None, started_at=1000000.0
    )
    report(
        args, _plan(tmp_path, False), tmp_path, tmp_path / "bag", tmp_path / "summary.json", 0, [2], monitor, 9.0, ""
    )
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["startup_s"] is None and "start-up to step 0 - s" in capsys.readouterr().out
