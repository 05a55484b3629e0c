"""A rogue server of the run's services and forged plant diagnostics change neither the run nor its word
(issue 21 items 8, 9).

rogue_servers.py, started before ``lss run``, serves /lss/plant/append_substructure and
/lss/plant/control, answering every request at once with an unsigned ``ok = false``, and publishes
20 statuses a second on /diagnostics that claim to be the plant's (counters zeroed, controllers 1-3
lost, 99999 steps/s, "stopped by request at step 5"). Before answers and diagnostics were signed, the
rogue's ``ok = false`` to the manager's append failed the run at its start, and forged counters made
an exact run exit 1 ("lost"). Now the manager takes only the plant's signed answers and statuses:
the run has its 5 substructures, no timeout and no lost controller, equal to the offline loop, and
its summary counts the forged statuses as an attack.

The plan grows (a stage every 0.4 s): a plan whose substructures are all appended at step 0 sends
its appends within the manager's first second, when the rogue's server may not have matched the
manager's client yet, and the attack then never lands (a CI run's rogue answered none).
"""

import json
import subprocess
import sys
from pathlib import Path

from conftest import ros_env
from test_distributed_run import _assert_equal_to_offline
from test_external_hosts import bag_as_collected
from test_forged_hosts import assert_clean_but_for_the_attack

from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.database import open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan

ROGUE = Path(__file__).with_name("rogue_servers.py")
OPTIONS = ("--no-plots", "--record-streams", "--out")
GROWING_5 = """
plan:
  name: rogue5
  stages: [{type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}, {type: truss_bay13}]
  stage_end: {rule: duration, duration: 0.4}
  t_end: 2.5
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 0.2, each_stage: true}
  controller: {enabled: true, law: pd_consensus}
"""


def test_a_rogue_server_and_forged_plant_diagnostics_change_nothing(tmp_path, domain, isolated_db):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(GROWING_5)
    key = RunKey.generate().write(tmp_path / "run.key")
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    env.pop(KEY_FILE_ENV, None)
    rogue = subprocess.Popen(
        [sys.executable, str(ROGUE), str(domain), "20"],
        env=env,
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert rogue.stdout.readline().strip() == "started", rogue.stderr.read()
        out = tmp_path / "run"
        res = subprocess.run(
            [
                sys.executable,
                "-m",
                "lss_cli.main",
                "run",
                "--plan",
                str(plan_file),
                "--key",
                str(key),
                *OPTIONS,
                str(out),
            ],
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        said, _ = rogue.communicate("", timeout=30)
    finally:
        if rogue.poll() is None:
            rogue.kill()
    log = out / "launch.log"
    output = res.stdout + res.stderr + (log.read_text() if log.exists() else "")
    rogue_report = json.loads(said.strip().splitlines()[-1])
    # the attack landed: the rogue answered appends the manager sent after stage 1
    assert rogue_report["answered"] >= 1, (rogue_report, output[-3000:])
    summary = json.loads((out / "summary.json").read_text())
    assert summary["stages"] == 5, output[-3000:]
    assert_clean_but_for_the_attack(res.returncode, output, summary)
    assert summary["forged_diagnostics"] > 0, summary
    # the rogue's unsigned answers to the manager's appends are counted in the attack too
    assert summary["attack"]["rejected_per_channel"].get("answers to its requests (manager)", 0) >= 1, summary
    assert "99999" not in res.stdout and "a rogue says no" not in res.stdout
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    _assert_equal_to_offline(offline, bag_as_collected(out / "bag"))
