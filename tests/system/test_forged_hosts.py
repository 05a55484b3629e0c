"""Forged host announcements neither hide the real host nor flood the log (issue 21 item 4).

A peer without the run's key (forger.py) announces ``/lss/rogue_host`` serving
1-5, each announcement with a random MAC, from before the run, while a real
``lss host`` serves 1-5. ``lss run --deploy external`` must find the real
host, run equal to the offline loop, and say that it refused forged
announcements in a bounded number of log lines (the first, then one per
10 s), not one line per message; and its summary counts them as an attack
(``refused_by_manager``: the announcements reach the manager alone), so the run
is not called clean. At 20 and 2,000 msg/s (one forger) and as a flood (two
forgers paced at 6,000 msg/s each). In that flood the manager once did not find
the real host within host_wait while it decoded every forged announcement
before checking its MAC (3 of 8 tries); a host now publishes its announcement
as the bytes its MAC covers, which the manager checks before decoding
(tests/ros/test_announcement_bytes.py).
"""

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import ros_env
from test_distributed_run import C5_SHORT, _assert_equal_to_offline
from test_external_hosts import _host, _run_external, _stop, bag_as_collected

from lss_core.auth import KEY_FILE_ENV, RunKey
from lss_core.database import open_database
from lss_core.offline import simulate_plan
from lss_core.plan import load_plan

FORGER = Path(__file__).with_name("forger.py")
REFUSED = "unauthenticated controller-host announcement"


def assert_clean_but_for_the_attack(code: int, output: str, summary: dict) -> None:
    """lss run's exit 0, or 1 with the attack its only degradation (lss run reports one as not clean)."""
    assert summary["timeouts"] == 0 and summary["lost_controllers"] == [] and not summary["failures"], summary
    if code != 0:
        assert code == 1 and summary["attack"] is not None, output[-4000:]
        assert [d for d in summary["degradations"] if not d.startswith("under attack")] == [], summary


@pytest.mark.parametrize(("rate", "workers"), [(20, 1), (2000, 1), (6000, 2)])
def test_forged_host_announcements_do_not_hide_the_real_host(tmp_path, domain, isolated_db, rate, workers):
    plan_file = tmp_path / "plan.yaml"
    plan_file.write_text(C5_SHORT)
    key = RunKey.generate().write(tmp_path / "run.key")
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    rogue_env = dict(env)
    rogue_env.pop(KEY_FILE_ENV, None)
    seconds = 400.0  # longer than the run may take (its timeout is 300 s): the forgers are stopped after it
    forgers = [
        subprocess.Popen(
            [sys.executable, str(FORGER), "hosts", str(domain), str(rate), str(seconds), "-1"],
            env=rogue_env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(workers)
    ]
    hosts = []
    try:
        for f in forgers:
            assert f.stdout.readline().strip() == "started"
        time.sleep(1.0)  # the forged announcements are on the domain before the host and the run
        hosts = [_host(key, "1-5", "controller_host_good", domain, env, tmp_path / "good.log")]
        out = tmp_path / "run"
        started = time.monotonic()
        code, output = _run_external(plan_file, key, out, env, 300, "--record-streams", "--host-wait", "20")
        run_s = time.monotonic() - started
        still_forging = all(f.poll() is None for f in forgers)
        ended = [(f.returncode, f.stderr.read()[-1000:]) for f in forgers if f.poll() is not None]
        assert code in (0, 1), output[-4000:]
        assert hosts[0].wait(30) == 0
    finally:
        _stop(hosts)
        for f in forgers:
            if f.poll() is None:
                f.kill()
    assert still_forging, (run_s, ended)  # the attack lasted the whole run
    summary = json.loads((out / "summary.json").read_text())
    assert_clean_but_for_the_attack(code, output, summary)
    # The forged announcements reach the manager alone: its refusals are the run's attack (exit 1, not clean).
    refused = (summary["attack"] or {}).get("rejected_per_channel", {}).get("controller-host announcements (manager)")
    assert code == 1 and refused, (code, summary["attack"])
    assert summary["controller_hosts"] == {"/lss/controller_host_good": "1-5"}
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(plan_file), sequences=db.sequence), db.load_model)
    col = bag_as_collected(out / "bag")
    assert len(col.measurements) == offline.y.size and len(col.commands) == offline.u.size
    _assert_equal_to_offline(offline, col)
    refusals = [line for line in output.splitlines() if REFUSED in line]
    assert 1 <= len(refusals) <= 2 + run_s / 10, (len(refusals), run_s)
