"""Starting a run's plant and manager (and, composed, its controllers) for a system test."""

import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from collector import Collector
from conftest import node_cmd, ros_env, write_params

from lss_cli.run_config import manager_parameters, plant_parameters
from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.plan import load_plan
from lss_core.resolved_plan import write_resolved_plan


@dataclass
class StartedRun:
    plan: object
    db: object
    key: RunKey
    collector: Collector
    procs: list
    resolved: object  # the run's lss_core.resolved_plan.ResolvedPlan (the file every node reads)


def start_run(tmp_path: Path, domain: int, processes, db_path, plan_text: str, deploy: str = "process") -> StartedRun:
    """Write the plan and the parameters, start the nodes with a run key, and a collector that has that key.

    The manager waits for the collector (``wait_for_readers``), so the
    collector sees the run from step 0. The caller closes the collector.
    """
    from lss_core.database import open_database

    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(plan_text)
    db = open_database(db_path, create=True)
    plan = load_plan(str(plan_file), sequences=db.sequence)
    resolved = write_resolved_plan(plan, tmp_path)
    params = write_params(
        tmp_path / "params.yaml",
        {
            "/lss/plant": plant_parameters(
                resolved,
                database=str(db_path),
                wait_for_readers="/test_collector",
                controllers_batched=deploy != "process",  # as lss run sets it
            ),
            "/lss/assembly_manager": manager_parameters(
                resolved,
                database=str(db_path),
                deploy=deploy,
                summary=str(tmp_path / "summary.json"),
                wait_for_readers="/test_collector",  # the test's collector sees the run from step 0
            ),
        },
    )
    key = RunKey.generate()
    env = ros_env(domain, LSS_DATABASE=db_path, **{KEY_FILE_ENV: key.write(tmp_path / "run.key")})
    collector = Collector(domain, len(plan.stages), key=key)
    if deploy == "composed":
        procs = [
            processes.start(
                node_cmd("sim_node.container", "--params-file", str(params)), env, tmp_path / "container.log"
            )
        ]
    else:
        procs = [
            processes.start(node_cmd("sim_node.plant_node", "--params-file", str(params)), env, tmp_path / "plant.log"),
            processes.start(
                node_cmd("sim_node.assembly_manager_node", "--params-file", str(params)), env, tmp_path / "manager.log"
            ),
        ]
    return StartedRun(plan, db, key, collector, procs, resolved)


def logs(tmp_path: Path) -> str:
    return "\n".join(f.read_text() for f in sorted(tmp_path.glob("*.log")))


def lss_run_keyed(plan_file, key, out, env) -> tuple[int, str]:
    """``lss run`` of ``plan_file`` with ``--key key`` into ``out`` (streams recorded, no plots):
    (exit code, its output followed by ``out/launch.log``)."""
    options = ["--key", str(key), "--out", str(out), "--no-plots", "--record-streams"]
    res = subprocess.run(
        [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(plan_file), *options],
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    log = out / "launch.log"
    return res.returncode, res.stdout + res.stderr + (log.read_text() if log.exists() else "")
