"""A rogue's transient-local command writer present from the first step does not knock a controller out
(issue 21 item 3).

The rogue (forger.py ``command``) sends unsigned ControlCommands for substructure 3 (the current step, 5 N,
about 180 msg/s) from a reliable transient-local writer of depth 1000, from before ``lss run
--record-streams`` starts. The control topic is volatile; a recorder that saw the rogue's writer first
read it transient-local, which the real (volatile) writer can never match, and controller 3's first
command waited for that recorder the whole start-up timeout (30 s): the plant timed it out, it was lost
and the run left the offline loop. Now a reader that can never match is not waited for: the run has no
timeout and equals the offline loop (its measurements, from the bag).
"""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from conftest import ros_env
from system_runs import lss_run_keyed
from test_distributed_run import C5_SHORT
from test_external_hosts import bag_as_collected
from test_forged_hosts import assert_clean_but_for_the_attack

from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.database import open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan

FORGER = Path(__file__).with_name("forger.py")


def test_a_rogue_transient_local_command_writer_from_the_first_step_changes_nothing(tmp_path, domain, isolated_db):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT)
    key = RunKey.generate().write(tmp_path / "run.key")
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    rogue_env = dict(env)
    rogue_env.pop(KEY_FILE_ENV, None)
    rogue = subprocess.Popen(
        [sys.executable, str(FORGER), "command", str(domain), "180", "120", "-1"],
        env=rogue_env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert rogue.stdout.readline().strip() == "started"
        time.sleep(1.0)  # its writer is on the graph before the run's recorder and controllers
        out = tmp_path / "run"
        t0 = time.monotonic()
        code, output = lss_run_keyed(plan_file, key, out, env)
        took = time.monotonic() - t0
        still_there = rogue.poll() is None
    finally:
        if rogue.poll() is None:
            rogue.kill()
    assert still_there
    assert "no command from controller" not in output, output[-4000:]
    assert took < 30.0, took  # no start-up timeout was waited out
    summary = json.loads((out / "summary.json").read_text())
    assert_clean_but_for_the_attack(code, output, summary)
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    col = bag_as_collected(out / "bag")
    steps, n = offline.y.shape
    scale = np.nanmax(np.abs(offline.y))
    for k in range(steps):
        for i in range(n):
            assert abs(col.measurements[(k, i + 1)][1] - offline.y[k, i]) <= 1e-9 * scale, (k, i)
