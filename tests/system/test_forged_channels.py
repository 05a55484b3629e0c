"""Forged samples on the run's channels never displace the real ones (issue 21 items 1, 2).

A peer without the run's key (forger.py) publishes PlantSteps (the newest
step number, y = 1 m) or AssemblyStates, each with a random MAC, at 20 and
200 messages per second and as a flood (two processes paced at 6,000 msg/s
each), from before the run or from step 100. 10,000 msg/s of forged plant
steps is not reached on these 2 cores: every forged sample goes to each of the
run's readers of the topic (5 controllers, the manager, the collector); see
FLOOD_AT_LEAST (forged states, checked on their bytes before decoding, reached
5,350-11,400 msg/s). Every
forged sample is refused; none may take the place of the real step or state
in a reader's history: the run equals the offline loop, no controller times
out and none is lost.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import ros_env
from forged_plans import GROW5
from system_runs import logs, start_run
from waiting import wait_for_exit

from lss_core.auth import KEY_FILE_ENV
from lss_core.offline import simulate_plan

FORGER = Path(__file__).with_name("forger.py")


C5 = """
plan:
  name: c5forged
  sequence: c5
  t_end: 30.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""


#: The flood: as fast as two forger processes go (each paced at 6,000 msg/s).
FLOOD = "flood"
#: Forger processes per attack.
WORKERS = {20: 1, 25: 1, 200: 1, FLOOD: 2}
#: Each worker's pace, msg/s.
PACE = {20: 20, 25: 25, 200: 200, FLOOD: 6_000}
#: Wall s a flood that lasts until a given step of the run goes on at most.
UNTIL_CAP = 90.0
#: Steps of the run a plant-step flood from step 100 lasts (the lockstep must go on in it).
STEPS_IN_FLOOD = 20
#: The flood's rate must reach this in all, msg/s (measured: plant steps 3,700-6,300 msg/s, states 5,350-11,400 msg/s; both are checked on their bytes).
FLOOD_AT_LEAST = 2_000


def _forgers(kind: str, domain: int, rate: int, seconds: float, from_step: int, until_step: int | None) -> list:
    env = ros_env(domain)
    env.pop(KEY_FILE_ENV, None)
    until = [] if until_step is None else [str(until_step), str(UNTIL_CAP)]
    procs = [
        subprocess.Popen(
            [sys.executable, str(FORGER), kind, str(domain), str(PACE[rate]), str(seconds), str(from_step), *until],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(WORKERS[rate])
    ]
    return procs


def _reports(forgers) -> list:
    """Each forger's report (its last line: sent, rate, start_step, end_step). A forger that printed its report
    and then does not exit within 180 s is killed; its report stands, since it describes the attack that was made
    (one flood run in 26 here failed on a forger still running 180 s after the run had ended)."""
    out = []
    for f in forgers:
        try:
            stdout, stderr = f.communicate(timeout=180)
            exited = True
        except subprocess.TimeoutExpired:
            f.kill()
            stdout, stderr = f.communicate(timeout=30)
            exited = False
        lines = stdout.strip().splitlines()
        assert lines and lines[-1].startswith("{"), f"forger: no report (exit code {f.returncode}): {stderr}"
        if exited:
            assert f.returncode == 0, stderr
        out.append(json.loads(lines[-1]))
    return out


def _attacked_run(
    tmp_path, domain, processes, db, plan_text, kind, rate, from_step, deploy="process", seconds=5.0, until_step=None
):
    """The run under attack; returns (plan, offline, collector, forgers' reports, plant's last status).

    The forgers send for ``seconds`` from step ``from_step`` (from 1 s before the run: ``seconds`` + 20), and with
    ``until_step`` then on until they have seen the run's step ``until_step``, for :data:`UNTIL_CAP` s in all at
    most: a flood that covers those steps on a machine of any speed (a slower one made 3 steps in a 5 s flood,
    and reached step 0 only after a 24 s one)."""
    forgers = []
    if from_step < 0:  # the attack is on the domain before the run's first process
        forgers = _forgers(kind, domain, rate, seconds + 20.0, from_step, until_step)
        for f in forgers:
            assert f.stdout.readline().strip() == "started"
        time.sleep(1.0)
    run = start_run(tmp_path, domain, processes, db, plan_text, deploy)
    try:
        if from_step >= 0:
            forgers = _forgers(kind, domain, rate, seconds, from_step, until_step)
        codes = wait_for_exit(run.procs, 240, "the attacked run's exit", detail=lambda: logs(tmp_path))
        reports = _reports(forgers)
        assert codes == [0] * len(run.procs), logs(tmp_path)
        run.collector.wait_for_run_end(tmp_path / "summary.json", commands=False, final_status=True)
    finally:
        for f in forgers:
            if f.poll() is None:
                f.kill()
        run.collector.close()
    offline = simulate_plan(run.plan, run.db.load_model)
    statuses = [st for d in run.collector.diagnostics for st in d.status if st.name == "/lss/plant"]
    status = {kv.key: kv.value for kv in statuses[-1].values}
    return run.plan, offline, run.collector, reports, status


def _assert_the_run_is_the_offline_loop(offline, collector, status, tmp_path):
    assert not collector.errors
    assert int(status["timeouts"]) == 0 and status["lost_controllers"] == "-", (status, logs(tmp_path)[-3000:])
    steps, n = offline.y.shape
    scale_y, scale_u = np.nanmax(np.abs(offline.y)), np.nanmax(np.abs(offline.u))
    for k in range(steps):
        for i in range(n):
            if np.isnan(offline.y[k, i]):
                continue
            assert abs(collector.measurements[(k, i + 1)][1] - offline.y[k, i]) <= 1e-9 * scale_y, (k, i)
            if k and not np.isnan(offline.u[k - 1, i]):
                assert abs(collector.applied[k][i] - offline.u[k - 1, i]) <= 1e-9 * scale_u, (k, i)


def _assert_attack(reports, rate, from_step):
    reached = sum(r["rate"] for r in reports)
    print(f"attack: {reached:.0f} msg/s in all, {reports}")  # shown with pytest -s: the rate the report quotes
    assert reached >= (FLOOD_AT_LEAST if rate == FLOOD else 0.9 * rate), reports
    if from_step >= 0:
        assert min(r["start_step"] for r in reports) >= from_step  # it came while the run went on


@pytest.mark.parametrize(
    ("rate", "from_step", "deploy"),
    [
        (20, 100, "process"),
        (200, 100, "process"),
        (FLOOD, 100, "process"),
        (200, -1, "process"),
        (200, 100, "hosts"),
        (FLOOD, 100, "hosts"),
        (FLOOD, -1, "process"),
        (FLOOD, -1, "hosts"),
    ],
)
def test_forged_plant_steps_do_not_take_the_real_steps_place(
    tmp_path, domain, processes, isolated_db, rate, from_step, deploy
):
    until = from_step + STEPS_IN_FLOOD if rate == FLOOD and from_step >= 0 else None
    _plan, offline, collector, reports, status = _attacked_run(
        tmp_path, domain, processes, isolated_db, C5, "step", rate, from_step, deploy, until_step=until
    )
    _assert_attack(reports, rate, from_step)
    _assert_the_run_is_the_offline_loop(offline, collector, status, tmp_path)
    if until is not None:
        # The lockstep goes on in the flood: its readers refuse forged steps on their bytes (decoding each first,
        # they fell behind, and the run made 2 steps in a 20 s flood). How fast it goes is the machine's: 14-100
        # steps/s here, 0.6-0.8 on a slower one, where the readers fall behind (flood_probe.py measures it).
        assert max(r["end_step"] for r in reports) >= until, reports


@pytest.mark.parametrize(
    ("rate", "from_step", "deploy"),
    [
        (25, -1, "process"),
        (25, 100, "process"),
        (200, 100, "process"),
        (200, -1, "composed"),
        # The flood (issue 21 item 2): two forgers at up to 6,000 msg/s each from step 100, while stage 3's new
        # controller process starts in it (2.2-4.9 s from step 102 to its first command here, which the plant
        # waits for with the start-up timeout). The controllers that were running read stage 3's state before the last step of
        # stage 2 and used to hold that step for good (the plant timed them out: "no command from controller 2
        # for step 101 after 5.018 s"); lss_core.lockstep.controller_sync now computes it with stage 2's
        # structure (tests/lockstep/test_state_before_its_step.py). In hosts:2 no process starts at a stage
        # change, yet the hosted controllers met the same order ("no command from controllers 1-2 for step 101
        # after 5.073 s" on the previous code).
        (FLOOD, 100, "process"),
        (FLOOD, 100, "hosts"),
        # The flood from 1 s before the run to step 110 (24 s of it): controllers timed out in every try (hosts:2
        # 51 and 8 timeouts, process 3 and 2) until a flooded reader's callback took the waiting plant step first
        # (AuthenticReader.first: the EventsExecutor calls back in arrival order).
        (FLOOD, -1, "hosts"),
        (FLOOD, -1, "process"),
    ],
)
def test_forged_assembly_states_do_not_hide_the_real_one(
    tmp_path, domain, processes, isolated_db, rate, from_step, deploy
):
    # A flood lasts over stage 3's append (at step 101) and the new controller's start; from before the run, over
    # the start-up and the first three stages.
    until = (from_step + 5 if from_step >= 0 else 110) if rate == FLOOD else None
    plan, offline, collector, reports, status = _attacked_run(
        tmp_path, domain, processes, isolated_db, GROW5, "state", rate, from_step, deploy, seconds=4.0, until_step=until
    )
    _assert_attack(reports, rate, from_step)
    _assert_the_run_is_the_offline_loop(offline, collector, status, tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["stages"] == 5
    if rate == FLOOD:  # the case in question: a stage was appended (and its new controller started) in the flood
        # The manager appends stage s at the plant's step k - 1 (k: the stage's first step).
        appended = [round(t / plan.h) - 1 for t in summary["stage_start_times_s"][1:]]
        flood = (min(r["start_step"] for r in reports), max(r["end_step"] for r in reports))
        assert any(flood[0] <= k <= flood[1] for k in appended), (flood, appended)
