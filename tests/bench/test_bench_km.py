"""The kilometre rows of ``lss bench --km`` and the built-in plans km300 and km1000 (issue 23 item 7).

Without a graph: ``lss run`` is replaced by small processes that end, that need a SIGINT, or that
ignore it, so that a run over its limit is seen to become a row that says so (never a crash).
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

import pytest

from lss_cli import bench_distributed as bench


@pytest.mark.parametrize(("name", "n"), [("km300", 300), ("km1000", 1000)])
def test_the_km_plans_are_n_truss_bays_at_t0_with_w_on_the_newest_tip_and_controllers_on(name, n, isolated_db):
    from lss_core.database import open_database
    from lss_core.plan import load_plan

    db = open_database(isolated_db)
    plan = load_plan(name, sequences=db.sequence)
    assert plan.name == name and len(plan.stages) == n
    assert {s.type_name for s in plan.stages} == {"truss_bay13"} and {s.start for s in plan.stages} == {0.0}
    assert [(ld.target, ld.frame, ld.force, ld.start, ld.end) for ld in plan.loads] == [
        ("newest", "tip", 2.0, 0.0, 2.0)
    ]
    assert plan.controller.enabled and plan.controller.law == "pd_consensus"
    assert plan.t_end == 1.0 and plan.h == 0.01
    assert bench.KM_PLANS[n] == name


def test_lss_simulate_runs_km300(isolated_db, tmp_path, capsys):
    from lss_cli.main import main

    out = tmp_path / "km300.npz"
    argv = ["simulate", "--plan", "km300", "--t-end", "0.05", "--out", str(out), "--database", str(isolated_db)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "km300 (mdma): 300 substructures, t = 0 .. 0.05 s, 5 steps" in text
    import numpy as np

    with np.load(out) as npz:
        assert npz["u"].shape == (6, 300) and np.abs(npz["u"][1:]).max() > 0  # closed loop


def _fake_run(summaries):
    """A stand-in for _run_until: records the command, writes the given summary, returns its code."""
    made = []

    def run(cmd, log, row, timeout):
        out = Path(cmd[cmd.index("--out") + 1])
        out.mkdir(parents=True)
        made.append((cmd[cmd.index("--plan") + 1], cmd[cmd.index("--deploy") + 1], "--no-record" not in cmd, timeout))
        code, summary = summaries[len(made) - 1]
        if summary is not None:
            (out / "summary.json").write_text(json.dumps(summary))
        row["_sampler"] = None
        row["ending"] = "exit 0" if code == 0 else "over the limit: SIGINT"
        return code, "the last line"

    return made, run


def test_km_rows_run_the_built_in_plans_and_a_run_over_its_limit_is_a_row_that_says_so(monkeypatch):
    ok = {"steps_per_s": 150.0, "startup_s": 12.0, "steps": 100, "t_end_s": 1.0}
    stopped_early = {"t_end_s": 0.0, "partial": True}  # no step 0 when it was stopped
    stopped_late = {"t_end_s": 0.42, "partial": True}
    degraded = {**ok, "degradations": ["40 command timeouts replaced by the timeout policy"], "failures": []}
    made, fake = _fake_run(
        [(0, ok), (None, stopped_early), (None, stopped_late), (3, None), (1, degraded)] + [(0, ok)] * 3
    )
    monkeypatch.setattr(bench, "_run_until", fake)
    rows = bench.km_rows(sizes=(1000, 300), deploys=("hosts:2", "composed"), timeouts={1000: 5.0, 300: 2.0})
    assert made[:4] == [
        ("km1000", "hosts:2", False, 5.0),
        ("km1000", "hosts:2", True, 5.0),
        ("km1000", "composed", False, 5.0),
        ("km1000", "composed", True, 5.0),
    ]
    assert made[4] == ("km300", "hosts:2", False, 2.0)
    first, early, late, failed, unclean = rows[:5]
    # a run that ended but not cleanly says why (the summary's failures and degradations), with its rates
    assert unclean["error"] == "lss run exit 1: 40 command timeouts replaced by the timeout policy"
    assert unclean["steps_per_s"] == 150.0
    assert first["steps_per_s"] == 150.0 and first["startup_s"] == 12.0 and first["step0"] and "error" not in first
    assert early["step0"] is False and early["steps_per_s"] is None
    assert early["error"] == "did not end within 5 s (before step 0; last output: the last line)"
    assert late["step0"] is True and "after step 0" in late["error"]
    assert failed["error"] == "lss run exit 3: the last line" and failed["step0"] is False
    assert all(r["plan"] == "km1000" and r["timeout_s"] == 5.0 for r in rows[:4])


SCRIPT = """
import os, signal, subprocess, sys, time
child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
print("child", child.pid, flush=True)
if sys.argv[1] == "obeys":
    def stop(*_):
        child.terminate(); child.wait(); print("ended its graph", flush=True); sys.exit(130)
    signal.signal(signal.SIGINT, stop)
elif sys.argv[1] == "ignores":
    signal.signal(signal.SIGINT, signal.SIG_IGN)
else:
    child.terminate(); child.wait(); print("done", flush=True); sys.exit(0)
time.sleep(60)
"""


def _child_gone(log: Path) -> bool:
    pid = int(log.read_text().split()[1])
    deadline = time.monotonic() + 5
    while time.monotonic() < deadline:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("mode", ["ends", "obeys", "ignores"])
def test_a_run_over_its_limit_is_stopped_as_a_user_would_and_its_whole_group_ends(mode, tmp_path, monkeypatch):
    monkeypatch.setattr(bench, "KM_END_GRACE_S", 1.0)
    script = tmp_path / "fake_lss_run.py"
    script.write_text(SCRIPT)
    row: dict = {}
    log = tmp_path / "log"
    t0 = time.monotonic()
    code, tail = bench._run_until([sys.executable, str(script), mode], log, row, timeout=1.5)
    took = time.monotonic() - t0
    assert row.pop("_sampler").samples  # the CPU was sampled meanwhile
    assert _child_gone(log)
    if mode == "ends":
        assert code == 0 and row["ending"] == "exit 0" and tail == "done" and took < 1.5
    elif mode == "obeys":
        assert code is None and tail == "ended its graph"
        assert row["ending"].startswith("over 2 s: SIGINT, lss run ended its graph in ")
        assert row["ending"].endswith("(exit 130)")
    else:
        assert code is None and row["ending"] == "over 2 s: SIGINT, then SIGKILL of its process group 1 s later"
        assert took >= 1.5 + 1.0


def test_the_km_targets_and_table_report_a_run_that_never_reached_step_0():
    from lss_cli.bench_report import check_targets, table_text

    rows = [
        {"n": 300, "deploy": "hosts:2", "record": False, "steps_per_s": 250.0, "startup_s": 8.0, "step0": True},
        {"n": 300, "deploy": "hosts:2", "record": True, "steps_per_s": 200.0, "startup_s": 9.0, "step0": True},
        {"n": 1000, "deploy": "hosts:2", "record": False, "steps_per_s": None, "startup_s": None, "step0": False,
         "timeout_s": 420.0, "error": "did not end within 420 s (before step 0; last output: x)"},
    ]  # fmt: skip
    for r in rows:
        r.update(streams=False, wall_s=1.0, ending="exit 0")
    res = {"quick": False, "machine": "test", "per_step": [], "mdma_scaling": [], "append": [], "distributed": []}
    res["distributed_km"] = rows
    got = {t["target"]: t for t in check_targets(res)}
    assert got["N=300 hosts:2 start-up (s)"]["holds"] and got["N=300 hosts:2 steps/s"]["holds"]
    assert not got["N=300 hosts:2 slowdown with a bag"]["holds"]  # 20 % slower with the bag
    assert got["N=1000 hosts:2 start-up (s)"]["value"] == 420.0 and not got["N=1000 hosts:2 start-up (s)"]["holds"]
    assert got["N=1000 hosts:2 steps/s"]["holds"] is None  # nothing measured
    res["targets"] = list(got.values())
    text = table_text(res)
    assert "kilometre rows" in text and "did not end within 420 s (before step 0" in text


def test_km_sizes_are_checked():
    from lss_cli.bench import km_sizes
    from lss_core.errors import InputError

    assert km_sizes("300,1000") == (300, 1000) and km_sizes("1000") == (1000,)
    with pytest.raises(InputError) as err:
        km_sizes("300,500")
    assert "--km-sizes" in str(err.value) and "500" in str(err.value)
