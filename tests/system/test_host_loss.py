"""A controller host SIGKILLed without ``--respawn``: its controllers are lost, the run goes on to its end.

c5 in hosts:2 (1-3 and 4-5), host 2 killed after step 200. The plant applies the timeout policy to 4 and
5 (reported once, per substructure), reads their control topics again a slice at a time
(sim_node.control_topic_rereads: at N = 1000, 500 subscriptions in one poll stood the plant still for
seconds and the manager ended the run as "the plant is gone"), keeps stepping with host 1, and the run
ends at its t_end with exit status 1 (commands were substituted).
"""

import json
import os
import re
import signal

from test_faults import PLAN, _lss_run, _pid_of, _wait_for_steps


def test_a_killed_host_without_respawn_loses_its_controllers_and_the_run_goes_on(tmp_path, domain, isolated_db):
    proc, out = _lss_run(
        tmp_path,
        domain,
        isolated_db,
        PLAN.format(t_end=6.0, respawn="false"),
        "--no-record",
        "--no-plots",
        "--deploy",
        "hosts:2",
    )
    _wait_for_steps(domain)
    os.kill(_pid_of(r"__node:=controller_host_2 ", domain), signal.SIGKILL)
    text, _ = proc.communicate(timeout=240)
    assert proc.returncode == 1, text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["end_reason"] == "end of plan" and summary["steps"] == 600, summary
    # 4 and 5 are lost once. Host 1 stays, but it may be lost with them at the kill's step and answer the next
    # (seen once in six: host 1 and the manager, which noticed the exit 1.0 s late, stood still about 1 s after
    # the SIGKILL); it is never lost again.
    lost = summary["lost_per_substructure"]
    assert lost.get("4") == 1 and lost.get("5") == 1 and set(lost) <= {"1", "2", "3", "4", "5"}, summary
    assert all(lost.get(i, 0) <= 1 for i in "123"), summary
    assert summary["plant_status"]["lost_controllers"] == "4,5", summary  # at the end: only host 2's
    log = (out / "launch.log").read_text()
    assert "the plant is gone" not in log
    assert "controller host 2 exited with code -9: controllers 4-5 lost" in log
    assert log.count("started controller host 2 ") == 1  # no respawn
    lines = re.findall(r"no command from controllers? (\S+) for step \d+ after ([0-9.]+) s: hold_last", log)
    assert len(lines) == 1 and lines[0][0] in ("4-5", "1-5") and float(lines[0][1]) >= 1.0, lines  # one line
    # (A few topics take one poll: no "reading N control topics" and "read ..." lines, as at N = 1000.)
    assert "controllers 4-5 timed out and their host sent no batch since: reading their control topics again" in log
    said = "DEGRADED: lost controllers (substituted by the timeout policy): "
    assert said + "4, 5\n" in text or said + "1, 2, 3, 4, 5\n" in text, text
