"""The distributed system (plant, manager, controllers) against the offline closed loop."""

import json

import numpy as np
import pytest
from collector import Collector
from conftest import node_cmd, pids_alive, ros_env, write_params
from system_runs import logs, start_run
from waiting import wait_for_exit

from lss_cli.run_config import manager_parameters, plant_parameters
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan
from lss_core.resolved_plan import write_resolved_plan

C5_SHORT = """
plan:
  name: c5short
  sequence: c5
  t_end: 2.5
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""

GROW = """
plan:
  name: grow3
  stages: [{type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}]
  stage_end: {rule: duration, duration: 0.5}
  t_end: 3.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 0.2, each_stage: true}
  controller: {enabled: true, law: pd_consensus}
"""


def _run(tmp_path, domain, processes, plan_text, deploy, env_db):
    run = start_run(tmp_path, domain, processes, env_db, plan_text, deploy)
    try:
        codes = wait_for_exit(run.procs, 120, f"the {deploy} run's exit", detail=lambda: _logs(tmp_path))
        if codes == [0] * len(run.procs):
            run.collector.wait_for_run_end(tmp_path / "summary.json", commands=run.plan.controller.enabled)
    finally:
        run.collector.close()
    assert codes == [0] * len(run.procs), _logs(tmp_path)
    offline = simulate_plan(run.plan, run.db.load_model)
    return run.plan, offline, run.collector, json.loads((tmp_path / "summary.json").read_text())


_logs = logs


def _assert_equal_to_offline(offline, col, rtol=1e-9):
    steps, n = offline.y.shape
    for k in range(steps):
        for i in range(n):
            if np.isnan(offline.y[k, i]):
                assert (k, i + 1) not in col.measurements
                continue
            _stage, y, ydot, tip_z = col.measurements[(k, i + 1)]
            scale_y = np.nanmax(np.abs(offline.y))
            assert abs(y - offline.y[k, i]) <= rtol * scale_y, (k, i)
            assert abs(ydot - offline.ydot[k, i]) <= rtol * np.nanmax(np.abs(offline.ydot)), (k, i)
            assert abs(tip_z - offline.tip_z[k, i]) <= rtol * np.nanmax(np.abs(offline.tip_z)), (k, i)
            u, law = col.commands[(k, i + 1)]
            assert abs(u - offline.u[k, i]) <= rtol * np.nanmax(np.abs(offline.u)), (k, i)
            assert law == "pd_consensus"


@pytest.mark.parametrize("deploy", ["process", "composed", "hosts"])
def test_distributed_c5_equals_the_offline_closed_loop(tmp_path, domain, processes, isolated_db, deploy):
    _plan, offline, col, summary = _run(tmp_path, domain, processes, C5_SHORT, deploy, isolated_db)
    assert len(col.measurements) == offline.y.size and len(col.commands) == offline.u.size
    assert not col.duplicates
    _assert_equal_to_offline(offline, col)
    assert summary["stages"] == 5
    assert abs(summary["peak_control_force_n"] - np.abs(offline.u).max()) <= 1e-9


@pytest.mark.parametrize("deploy", ["process", "composed", "hosts"])
def test_a_substructure_appended_mid_run_gets_its_controller_and_neighbours(
    tmp_path, domain, processes, isolated_db, deploy
):
    """A growing plan equals the offline loop in every deployment, without a stall at an append (issue 12 item 19)."""
    _plan, offline, col, summary = _run(tmp_path, domain, processes, GROW, deploy, isolated_db)
    assert "no command from controller" not in _logs(tmp_path)
    assert list(offline.stage_start_step) == [0, 51, 102]
    _assert_equal_to_offline(offline, col)
    # The neighbour lists grew with the structure, ending with a chain of three.
    last = col.states[-1]
    assert last.stage == 3 and [list(s.neighbours) for s in last.substructures] == [[2], [1, 3], [2]]
    assert summary["stage_start_times_s"] == pytest.approx([0.0, 0.51, 1.02])
    if deploy == "process":  # every process is gone after the run, the manager's controllers included
        assert not pids_alive([int(x) for x in _controller_pids(tmp_path)])


def _controller_pids(tmp_path):
    import re

    return re.findall(r"started controller \d+ \(pid (\d+)\)", (tmp_path / "manager.log").read_text())


def test_a_controller_that_never_answers_triggers_the_timeout_policy(tmp_path, domain, processes, isolated_db):
    """No controller process at all (deploy: none) but the plant expects them: policy 'zero'."""
    from dataclasses import replace

    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT.replace("t_end: 2.5", "t_end: 1.0"))
    from lss_core.database import open_database

    db = open_database(isolated_db, create=True)
    plan = load_plan(str(plan_file), sequences=db.sequence)
    resolved = write_resolved_plan(plan, tmp_path)
    plant = plant_parameters(
        resolved,
        database=str(isolated_db),
        timeout_policy="zero",
        command_timeout=0.2,
        wait_for_readers="/test_collector",
    )
    plant["startup_timeout"] = 0.5
    params = write_params(
        tmp_path / "params.yaml",
        {
            "/lss/plant": plant,
            "/lss/assembly_manager": manager_parameters(
                resolved,
                database=str(isolated_db),
                deploy="none",
                summary=str(tmp_path / "summary.json"),
                wait_for_readers="/test_collector",  # the test's collector sees the run from step 0
            ),
        },
    )
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    collector = Collector(domain, 5)
    try:
        procs = [
            processes.start(node_cmd("sim_node.plant_node", "--params-file", str(params)), env, tmp_path / "plant.log")
        ]
        # /diagnostics is volatile: the collector has the plant's status (sent every second while it
        # waits) before the run starts.
        collector.wait_for(lambda: collector.diagnostics, 30, "the plant's first status on /diagnostics")
        procs.append(
            processes.start(
                node_cmd("sim_node.assembly_manager_node", "--params-file", str(params)), env, tmp_path / "manager.log"
            )
        )
        wait_for_exit(procs, 60, "the run's exit", detail=(tmp_path / "plant.log").read_text)
        assert [p.poll() for p in procs] == [0, 0], (tmp_path / "plant.log").read_text()
        collector.wait_for_run_end(tmp_path / "summary.json", commands=False, final_status=True)
    finally:
        collector.close()
    diags = collector.diagnostics
    # The plant's status on /diagnostics names the controllers it has given up waiting for
    # (the one-off WARN at the timeout may precede discovery; the status repeats every second).
    lost = [kv.value for d in diags for st in d.status for kv in st.values if kv.key == "lost_controllers"]
    assert "1,2,3,4,5" in lost, lost
    timeouts = [int(kv.value) for d in diags for st in d.status for kv in st.values if kv.key == "timeouts"]
    assert max(timeouts) >= 5
    # With every command replaced by zero, the run is the open loop.
    open_loop = simulate_plan(replace(plan, controller=replace(plan.controller, enabled=False)), db.load_model)
    assert not collector.commands
    for (k, i), (_stage, y, _ydot, _tip_z) in collector.measurements.items():
        assert abs(y - open_loop.y[k, i - 1]) <= 1e-9 * np.abs(open_loop.y).max()
    assert len(collector.measurements) == open_loop.y.size


def test_a_plan_with_another_law_and_parameters_runs_distributed_as_offline(tmp_path, domain, processes, isolated_db):
    text = C5_SHORT.replace("t_end: 2.5", "t_end: 0.5").replace("law: pd_consensus}", "law: dvf, params: {gain: 20.0}}")
    _plan, offline, col, _summary = _run(tmp_path, domain, processes, text, "process", isolated_db)
    steps, n = offline.u.shape
    for k in range(steps):
        for i in range(n):
            u, law = col.commands[(k, i + 1)]
            assert law == "dvf" and abs(u - offline.u[k, i]) <= 1e-9 * np.abs(offline.u).max()


W6_SHORT = """
plan:
  name: w6short
  sequence: solar_wing6
  t_end: 0.5
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""


def test_a_solar_wing_of_six_panels_runs_on_two_hosts_as_offline(tmp_path, domain, processes, isolated_db):
    """Panels (plate substructures, Eq. 1 joints, Eq. 4 root) through the same graph: equal to the offline loop."""
    _plan, offline, col, summary = _run(tmp_path, domain, processes, W6_SHORT, "hosts", isolated_db)
    assert summary["stages"] == 6
    _assert_equal_to_offline(offline, col)
