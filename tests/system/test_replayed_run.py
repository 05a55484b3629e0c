"""A replay of an earlier run's traffic into a later run with the same key is refused whole (issue 21 item 6).

Run A (a c5 plan with a 5 N tip load, 1 s) is recorded with ``--record-streams``; run B (the c5 plan of
the other system tests, 2.5 s) uses the same ``--key`` file. During B a peer that recorded A
(replayer.py) sends, for every step k B's plant publishes, A's recorded commands of step k and A's ack
of step k (A's finishing ack at step 100 among them), and at step 50 three append requests as A's
manager signed them. Before MACs were bound to the run, A's commands were taken in B (they differ:
another load), A's finishing ack could end B at step 100, and the appends attached substructures 6-8.
Now every replayed message is refused: B runs its 250 steps with 5 substructures, equal to the offline
loop, the appends are answered "not signed", and the summary reports the attack.
"""

import json
import subprocess
import sys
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

REPLAYER = Path(__file__).with_name("replayer.py")
EARLIER = C5_SHORT.replace("t_end: 2.5", "t_end: 1.0").replace("force: 2.0", "force: 5.0").replace("c5short", "c5a")


def test_an_earlier_runs_traffic_replayed_with_the_same_key_is_refused_whole(tmp_path, domain, isolated_db):
    key = RunKey.generate().write(tmp_path / "shared.key")
    env = ros_env(domain, LSS_DATABASE=isolated_db)
    env.pop(KEY_FILE_ENV, None)
    (tmp_path / "a.yaml").write_text(EARLIER)
    (tmp_path / "b.yaml").write_text(C5_SHORT)
    code, output = lss_run_keyed(tmp_path / "a.yaml", key, tmp_path / "a", env)
    assert code == 0, output[-4000:]
    replayer = subprocess.Popen(
        [sys.executable, str(REPLAYER), str(tmp_path / "a" / "bag"), str(tmp_path / "a" / "run.id"), str(domain), "50"],
        env={**env, KEY_FILE_ENV: str(key)},
        stdin=subprocess.PIPE,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        assert replayer.stdout.readline().strip() == "started", replayer.stderr.read()
        code, output = lss_run_keyed(tmp_path / "b.yaml", key, tmp_path / "b", env)
        said, err = replayer.communicate("", timeout=30)
    finally:
        if replayer.poll() is None:
            replayer.kill()
    replay = json.loads(said.strip().splitlines()[-1])
    assert replay["replayed"] > 500, (replay, err[-2000:])  # 5 commands and an ack for each of A's 101 steps
    assert len(replay["append_answers"]) == 3 and all("not signed" in a for a in replay["append_answers"]), replay
    summary = json.loads((tmp_path / "b" / "summary.json").read_text())
    assert summary["stages"] == 5, summary
    assert_clean_but_for_the_attack(code, output, summary)
    db = open_database(isolated_db)
    offline = simulate_plan(load_plan(str(tmp_path / "b.yaml"), sequences=db.sequence), db.load_model)
    col = bag_as_collected(tmp_path / "b" / "bag")
    steps, n = offline.y.shape
    assert steps == 251 and max(k for k, _ in col.measurements) == steps - 1  # not ended at A's last step
    scale = np.nanmax(np.abs(offline.y))
    for k in range(steps):
        for i in range(n):
            assert abs(col.measurements[(k, i + 1)][1] - offline.y[k, i]) <= 1e-9 * scale, (k, i)
