"""Swapping a substructure's control law while the run goes on (lockstep: exact)."""

import subprocess
import sys

import numpy as np
from collector import Collector
from conftest import node_cmd, ros_env, write_params
from waiting import wait_for_exit

from lss_cli.run_config import manager_parameters, plant_parameters
from lss_core.database import open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan
from lss_core.resolved_plan import write_resolved_plan

PLAN = """
plan:
  name: c5swap
  sequence: c5
  t_end: {t_end}
  loads:
    - {{target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}}
  controller: {{enabled: true, law: pd_consensus}}
  swaps:
{swaps}
"""


def _start(tmp_path, domain, processes, isolated_db, t_end, swaps, deploy="process"):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(PLAN.format(t_end=t_end, swaps=swaps or "    []"))
    db = open_database(isolated_db, create=True)
    plan = load_plan(str(plan_file), sequences=db.sequence)
    resolved = write_resolved_plan(plan, tmp_path)
    params = write_params(
        tmp_path / "params.yaml",
        {
            "/lss/plant": plant_parameters(resolved, database=str(isolated_db), wait_for_readers="/test_collector"),
            "/lss/assembly_manager": manager_parameters(
                resolved,
                database=str(isolated_db),
                deploy=deploy,
                summary=str(tmp_path / "summary.json"),
                wait_for_readers="/test_collector",  # the lockstep topics latch one step: see the run from step 0
            ),
        },
    )
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    collector = Collector(domain, 5)
    module = "sim_node.container" if deploy == "composed" else None
    if module:
        procs = [processes.start(node_cmd(module, "--params-file", str(params)), env, tmp_path / "container.log")]
    else:
        procs = [
            processes.start(node_cmd("sim_node.plant_node", "--params-file", str(params)), env, tmp_path / "plant.log"),
            processes.start(
                node_cmd("sim_node.assembly_manager_node", "--params-file", str(params)), env, tmp_path / "manager.log"
            ),
        ]
    return plan, db, collector, procs, env


def _wait(procs, log, timeout=180):
    """The exit codes of the run's processes, once they have all exited."""
    return wait_for_exit(procs, timeout, "the run's exit", detail=log.read_text)


def test_scripted_swaps_reproduce_the_offline_loop_with_the_same_swaps(tmp_path, domain, processes, isolated_db):
    """Two swaps of different substructures at the same step, and one later."""
    swaps = (
        "    - {t: 1.0, substructure: 3, law: pd_local}\n"
        "    - {t: 1.0, substructure: 1, law: dvf, params: {gain: 30.0}}\n"
        "    - {t: 1.5, substructure: 5, law: 'off'}"
    )
    plan, db, col, procs, _ = _start(tmp_path, domain, processes, isolated_db, 2.0, swaps)
    try:
        assert _wait(procs, tmp_path / "manager.log") == [0, 0], (tmp_path / "manager.log").read_text()
        col.wait_for_run_end(tmp_path / "summary.json")
    finally:
        col.close()
    off = simulate_plan(plan, db.load_model)
    steps, n = off.u.shape
    assert len(col.commands) == steps * n
    u = np.array([[col.commands[(k, i + 1)][0] for i in range(n)] for k in range(steps)])
    laws = [[col.commands[(k, i + 1)][1] for i in range(n)] for k in range(steps)]
    assert np.abs(u - off.u).max() <= 1e-9 * np.abs(off.u).max()
    # No step missing or computed twice; each law from its step on, the others untouched.
    assert not col.duplicates
    assert [laws[k][2] for k in (99, 100)] == ["pd_consensus", "pd_local"]
    assert [laws[k][0] for k in (99, 100)] == ["pd_consensus", "dvf"]
    assert [laws[k][4] for k in (149, 150)] == ["pd_consensus", "off"] and u[150:, 4].tolist() == [0.0] * (steps - 150)
    assert {laws[k][j] for k in range(steps) for j in (1, 3)} == {"pd_consensus"}


def test_live_switch_strict_unknown_law_changes_nothing_and_a_real_switch_takes_effect(
    tmp_path, domain, processes, isolated_db
):
    _plan, _db, col, procs, env = _start(tmp_path, domain, processes, isolated_db, 150.0, "")
    lss = [sys.executable, "-m", "lss_cli.main", "controller"]
    try:
        col.wait_for(lambda: col.has_command_from(2), 60, "a command from controller 2")
        for _ in range(3):  # graph discovery on a loaded machine may miss a node: ask again
            listing = subprocess.run(
                [*lss, "list", "--domain", str(domain)], env=env, capture_output=True, text=True, timeout=60
            )
            if "/lss/controller_2: law pd_consensus" in listing.stdout:
                break
        assert "/lss/controller_2: law pd_consensus" in listing.stdout, listing.stdout
        bad = subprocess.run(
            [*lss, "switch", "2", "no_such_law", "--strict", "--domain", str(domain)],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert bad.returncode != 0 and "no_such_law" in (bad.stdout + bad.stderr)
        same = subprocess.run(
            [*lss, "switch", "2", "pd_consensus", "--domain", str(domain)],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert same.returncode == 0 and "already in place" in same.stdout
        good = subprocess.run(
            [*lss, "switch", "2", "pd_local", "--param", "kp=80", "--domain", str(domain)],
            env=env,
            capture_output=True,
            text=True,
            timeout=60,
        )
        assert good.returncode == 0, good.stdout + good.stderr
        effective = int(good.stdout.rsplit("effective step ", 1)[1].rstrip(")\n"))
        assert _wait(procs, tmp_path / "manager.log") == [0, 0], (tmp_path / "manager.log").read_text()
        col.wait_for_run_end(tmp_path / "summary.json")
    finally:
        col.close()
    laws = {k: v[1] for (k, i), v in col.commands.items() if i == 2}
    assert {laws[k] for k in laws if k < effective} == {"pd_consensus"}
    assert {laws[k] for k in laws if k >= effective} == {"pd_local"}
    # The step of the switch is computed with the new law on the measured values.
    _stage, y, ydot, _ = col.measurements[(effective, 2)]
    assert abs(col.commands[(effective, 2)][0] - (80.0 * y + 5.0 * ydot)) <= 1e-12 * max(1.0, abs(y))
    steps = max(k for k, _ in col.commands) + 1
    assert len(laws) == steps  # no step missing
