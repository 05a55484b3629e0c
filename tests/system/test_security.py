"""A peer on the domain without the run's key changes nothing of the run (issue 12 items 1-3).

The rogue (rogue_peer.py, with two flood processes of its own) forges
commands for substructure 3 at the current step (5 N and 1e300 N) at more
about 10,000 messages per second, a finishing ack, an assembly state, and
calls that stop the plant, append a substructure and switch a law. The run must still equal the
offline loop, every forged message that reached the plant must be counted
as rejected_unauthenticated, and every service call must be refused.
"""

import contextlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
from conftest import ros_env
from system_runs import start_run
from test_distributed_run import _logs
from test_lss_run import processes_in_domain
from waiting import wait_for_exit

from lss_core.auth import KEY_FILE_ENV
from lss_core.offline import simulate_plan

C5_FLOODED = """
plan:
  name: c5short
  sequence: c5
  t_end: 80.0
  loads:
    - {target: newest, frame: tip, force: 2.0, start: 0.0, end: 2.0}
  controller: {enabled: true, law: pd_consensus}
"""

ROGUE = Path(__file__).with_name("rogue_peer.py")
#: Forged commands the rogue sends after the flood on a writer that drops none of them.
BURST = 2000


def test_a_rogue_peer_and_a_flood_of_forged_commands_leave_the_run_equal_to_the_offline_loop(
    tmp_path, domain, processes, isolated_db
):
    run = start_run(tmp_path, domain, processes, isolated_db, C5_FLOODED)
    plan, db, collector, procs = run.plan, run.db, run.collector, run.procs
    try:
        rogue_env = ros_env(domain)
        rogue_env.pop(KEY_FILE_ENV, None)
        # The run's processes yield the CPU to the attacker (nice 10; controllers started later inherit
        # it from the manager), whose flood comes from two processes (rogue_peer.FLOOD_WORKERS): on two
        # cores shared with the run, one process alone reached only 7,900-8,700 msg/s once the run
        # stepped at full speed. A stronger attack, the same checks.
        for pid in processes_in_domain(domain):
            with contextlib.suppress(OSError):
                for tid in os.listdir(f"/proc/{pid}/task"):  # nice is per thread on Linux: DDS's threads too
                    os.setpriority(os.PRIO_PROCESS, int(tid), 10)
        rogue = subprocess.run(
            [sys.executable, str(ROGUE), str(domain), "3.0", "12000", str(BURST)],
            env=rogue_env,
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert rogue.returncode == 0, rogue.stderr
        report = json.loads(rogue.stdout.strip().splitlines()[-1])
        codes = wait_for_exit(procs, 120, "the run's exit", detail=lambda: _logs(tmp_path))
        assert codes == [0, 0], _logs(tmp_path)
        collector.wait_for_run_end(tmp_path / "summary.json", final_status=True, flooded=(3,))
    finally:
        collector.close()
    # The flood really was one: paced at 12,000 msg/s, about 10,000 msg/s reached (9,628 in a CI run where a
    # worker stalled; up to 150 ms of the 3 s was seen on a loaded machine).
    assert report["rate"] >= 9_000, report
    assert {name: a["ok"] for name, a in report["answers"].items()} == {"stop": False, "append": False, "switch": False}
    assert all("not signed" in a["message"] for a in report["answers"].values())
    offline = simulate_plan(plan, db.load_model)
    assert not collector.errors
    # Every measurement, and the U the plant applied at every step, equal the offline loop. (The
    # collector is a Python node behind the same flood: the commands it read are checked where it has them.)
    steps, n = offline.y.shape
    scale_y, scale_u = np.nanmax(np.abs(offline.y)), np.nanmax(np.abs(offline.u))
    for k in range(steps):
        for i in range(n):
            assert abs(collector.measurements[(k, i + 1)][1] - offline.y[k, i]) <= 1e-9 * scale_y, (k, i)
            if k:
                assert abs(collector.applied[k][i] - offline.u[k - 1, i]) <= 1e-9 * scale_u, (k, i)
            if (k, i + 1) in collector.commands:
                assert abs(collector.commands[(k, i + 1)][0] - offline.u[k, i]) <= 1e-9 * scale_u, (k, i)
    # Every command of the substructures not flooded is in; of substructure 3, those the collector kept.
    assert all((k, i) in collector.commands for k in range(steps) for i in (1, 2, 4, 5))
    last = [st for d in collector.diagnostics for st in d.status if st.name == "/lss/plant"][-1]
    status = {kv.key: kv.value for kv in last.values}
    assert int(status["timeouts"]) == 0 and status["lost_controllers"] == "-"
    # The flood and the burst both came while the run went on (8001 steps).
    assert report["flood_end_step"] < report["burst_end_step"] < steps - 1, report
    # Every forged message that reached the plant was counted: the burst's writer drops nothing
    # (KEEP_ALL, every sample acknowledged), and the plant's count rose by exactly the burst.
    # (The flood's KEEP_LAST writer drops what its readers do not take in time: only bounded above.)
    assert report["burst_acked"], report
    assert report["counted_after"] - report["counted_before"] == BURST, report
    assert int(status["rejected_unauthenticated_3"]) <= report["sent"] + BURST
    assert int(status["rejected_unauthenticated"]) <= report["sent"] * 1.01 + BURST  # + one forged ack per 100
    assert collector.foreign > 0  # the forged messages were on the topics, and the collector saw them too
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["stages"] == 5 and abs(summary["peak_control_force_n"]) < 10.0
