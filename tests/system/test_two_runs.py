"""A second run on a domain that holds one is refused at once, naming the reason and the fix (issue 21 item 5).

Before, the second run's service calls reached the first run's plant too, which refused them as "not
signed with the run's key": the second run always failed, late, with a message that named neither the
other run nor ``--domain``. The first run must go on untouched, equal to the offline loop.
"""

import subprocess
import sys
import time

from system_runs import logs, start_run
from test_forged_channels import C5, _assert_the_run_is_the_offline_loop
from waiting import wait_for_exit

from lss_core.offline import simulate_plan


def test_a_second_run_on_the_domain_is_refused_at_once(tmp_path, domain, processes, isolated_db):
    run = start_run(tmp_path, domain, processes, isolated_db, C5)
    try:
        run.collector.wait_for_step(50, timeout=120)
        first = tmp_path / "first_plan.yaml"
        first.write_text(C5)
        t0 = time.monotonic()
        options = ["--domain", str(domain), "--out", str(tmp_path / "second"), "--no-plots", "--no-record"]
        second = subprocess.run(
            [sys.executable, "-m", "lss_cli.main", "run", "--plan", str(first), *options, "--t-end", "1.0"],
            capture_output=True,
            text=True,
            timeout=120,
        )
        took = time.monotonic() - t0
        codes = wait_for_exit(run.procs, 240, "the first run's exit", detail=lambda: logs(tmp_path))
        assert codes == [0, 0], logs(tmp_path)
        run.collector.wait_for_run_end(tmp_path / "summary.json", commands=False, final_status=True)
    finally:
        run.collector.close()
    said = second.stdout + second.stderr
    assert second.returncode != 0 and took < 10.0, (second.returncode, took, said[-2000:])
    assert f"another run is on ROS domain {domain}" in said and "--domain" in said, said[-2000:]
    assert not (tmp_path / "second" / "summary.json").exists()  # the refused run started nothing
    offline = simulate_plan(run.plan, run.db.load_model)
    statuses = [st for d in run.collector.diagnostics for st in d.status if st.name == "/lss/plant"]
    status = {kv.key: kv.value for kv in statuses[-1].values}
    _assert_the_run_is_the_offline_loop(offline, run.collector, status, tmp_path)
