"""A node given another plan than the assembly manager's refuses to run, naming both hashes and the file.

The manager announces the sha256 of the run's resolved plan file in every
/lss/assembly_state (lss_core.resolved_plan); the plant and each controller
compare it with the hash of the file they were given.
"""

import re

from conftest import node_cmd, ros_env, write_params
from test_distributed_run import C5_SHORT
from waiting import wait_for_exit

from lss_cli.run_config import manager_parameters, plant_parameters
from lss_core.database import open_database
from lss_core.plan import load_plan
from lss_core.resolved_plan import write_resolved_plan


def _two_plans(tmp_path, db_path):
    """The run's resolved plan and another one (h halved), each in a directory of its own."""
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT)
    plan = load_plan(str(plan_file), sequences=open_database(db_path, create=True).sequence)
    run = write_resolved_plan(plan, tmp_path / "run")
    other = write_resolved_plan(plan.with_overrides(h=plan.h / 2), tmp_path / "other")
    assert run.sha256 != other.sha256
    return run, other


def _start(processes, tmp_path, domain, db_path, plant_plan, manager_plan, manager_timeout=20.0):
    manager = manager_parameters(manager_plan, database=str(db_path), deploy="none")
    manager["startup_timeout"] = manager_timeout
    params = write_params(
        tmp_path / "params.yaml",
        {
            "/lss/plant": plant_parameters(plant_plan, database=str(db_path)),
            "/lss/assembly_manager": manager,
        },
    )
    env = ros_env(domain, LSS_DATABASE=db_path)
    procs = [
        processes.start(node_cmd(module, "--params-file", str(params)), env, tmp_path / f"{name}.log")
        for module, name in (("sim_node.plant_node", "plant"), ("sim_node.assembly_manager_node", "manager"))
    ]
    return env, procs


def _names_both(text: str, own, manager_hash: str) -> bool:
    return own.sha256 in text and manager_hash in text and str(own.path) in text


def test_a_plant_with_another_plan_refuses_and_the_run_does_not_start(tmp_path, domain, processes, isolated_db):
    run, other = _two_plans(tmp_path, isolated_db)
    _, procs = _start(processes, tmp_path, domain, isolated_db, other, run)
    codes = wait_for_exit(procs, 60, "the refused run's end", detail=lambda: (tmp_path / "plant.log").read_text())
    plant_log, manager_log = (tmp_path / "plant.log").read_text(), (tmp_path / "manager.log").read_text()
    assert codes[0] == 2 and codes[1] != 0, (codes, plant_log, manager_log)
    assert _names_both(plant_log, other, run.sha256), plant_log
    assert "refused: another plan" in manager_log, manager_log
    assert not re.search(r"started at step", manager_log)


def test_a_controller_with_another_plan_refuses_to_run(tmp_path, domain, processes, isolated_db):
    run, other = _two_plans(tmp_path, isolated_db)
    env, _ = _start(processes, tmp_path, domain, isolated_db, run, run, manager_timeout=60.0)
    controller = processes.start(
        node_cmd("controller_nodes.controller_node", "-r", "__node:=controller_1", "-r", "__ns:=/lss",
                 "-p", "substructure:=1", "-p", f"plan_file:={other.path}", "-p", f"plan_hash:={other.sha256}"),
        env,
        tmp_path / "controller.log",
    )  # fmt: skip
    (code,) = wait_for_exit(
        [controller], 60, "the controller's refusal", lambda: (tmp_path / "controller.log").read_text()
    )
    log = (tmp_path / "controller.log").read_text()
    assert code == 2, log
    assert _names_both(log, other, run.sha256), log


def test_a_plan_file_changed_after_it_was_written_is_refused_at_start(tmp_path, domain, processes, isolated_db):
    run, _ = _two_plans(tmp_path, isolated_db)
    run.path.write_text(run.path.read_text().replace("t_end: 2.5", "t_end: 2.0"))
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    controller = processes.start(
        node_cmd("controller_nodes.controller_node", "-p", "substructure:=1", "-p", f"plan_file:={run.path}",
                 "-p", f"plan_hash:={run.sha256}"),
        env,
        tmp_path / "controller.log",
    )  # fmt: skip
    (code,) = wait_for_exit([controller], 30, "the controller's refusal")
    log = (tmp_path / "controller.log").read_text()
    assert code == 2 and run.sha256 in log and str(run.path) in log, log
