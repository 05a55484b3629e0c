"""The Dask engine, checked from outside: a local cluster gives the serial table; on a real
``dask scheduler`` with two ``dask worker`` processes (127.0.0.1), one SIGKILLed mid-campaign,
every case appears exactly once and equals ``lss simulate`` of its plan.

Heavy (cluster processes on 2 shared cores): run under the shared lock,
``flock /tmp/lss-heavy.lock .venv/bin/python -m pytest -q tests/campaign -m heavy -p no:cacheprovider``.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from lss_cli.main import main

pytestmark = pytest.mark.heavy

PLAN = """\
plan:
  name: tiny
  sequence: c5
  t_end: {t_end}
  loads:
    - {{target: newest, frame: tip, force: 2.0, start: 0.0, end: 0.2}}
  controller: {{enabled: true, law: pd_consensus}}
"""
SPEC = """\
campaign:
  plan: plan.yaml
  variations:
    - path: controller.gains.last.kp
      grid: {values: [50.0, 200.0]}
    - path: controller.gains.last.kd
      grid: {values: [10.0, 20.0, 40.0, 80.0]}
"""
#: Columns that differ between runs of the same case (where and how long it ran).
RUN_COLUMNS = ("wall_s", "cpu_s", "worker")
ARRAYS = ("t", "tip_z", "y", "ydot", "u", "constraint_residual", "constraint_velocity_residual", "stage_start_step")


def table(out: Path) -> dict:
    rows = pq.read_table(out / "results.parquet").to_pylist()
    return {r["id"]: {k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in rows}


def same_rows(a: dict, b: dict) -> bool:
    """Equal tables: NaN equal to NaN (a stage that never settled)."""
    if a.keys() != b.keys():
        return False
    for case_id in a:
        for k, v in a[case_id].items():
            w = b[case_id][k]
            if isinstance(v, float) and isinstance(w, float) and np.isnan(v) and np.isnan(w):
                continue
            if isinstance(v, list) and isinstance(w, list):
                if not np.array_equal(np.array(v, float), np.array(w, float), equal_nan=True):
                    return False
                continue
            if v != w:
                return False
    return True


def _env() -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    env.update(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
    return env


def test_the_local_cluster_gives_the_serial_table(write_spec, campaign_db, tmp_path, capsys):
    spec = write_spec(SPEC, plan=PLAN.format(t_end=1.0))
    serial, local = tmp_path / "serial", tmp_path / "local"
    db = ["--database", str(campaign_db)]
    assert main(["campaign", "run", str(spec), "--out", str(serial), "--serial", *db]) == 0
    argv = ["campaign", "run", str(spec), "--out", str(local), "--workers", "2", "--dashboard", "none", *db]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "Dask dashboard: none" in text and "9/9 cases done (0 failed)" in text
    assert same_rows(table(serial), table(local))
    workers = {r["worker"] for r in pq.read_table(local / "results.parquet").to_pylist()}
    assert len(workers) == 2 and all(w.rsplit(":", 1)[1] != str(os.getpid()) for w in workers)


def _start(cmd, cwd, log):
    return subprocess.Popen(cmd, cwd=cwd, env=_env(), stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def _stop(proc) -> None:
    if proc.poll() is None:
        proc.terminate()
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(timeout=20)


def test_a_killed_worker_s_cases_run_elsewhere_exactly_once(write_spec, campaign_db, tmp_path, capsys):
    from distributed import Client

    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or "dask"
    spec = write_spec(SPEC, plan=PLAN.format(t_end=4.0))
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "cluster.log", "w")  # closed in finally
    procs = []
    try:
        sched = [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"]
        procs.append(_start([*sched, "--scheduler-file", str(sched_file)], tmp_path, log))
        deadline = time.monotonic() + 60
        while not sched_file.is_file() and time.monotonic() < deadline:
            time.sleep(0.1)
        assert sched_file.is_file(), (tmp_path / "cluster.log").read_text()
        worker = [dask, "worker", "--scheduler-file", str(sched_file), "--nthreads", "1", "--no-nanny"]
        worker += ["--no-dashboard", "--host", "127.0.0.1"]
        victim = _start([*worker, "--name", "victim"], tmp_path, log)
        survivor = _start([*worker, "--name", "survivor"], tmp_path, log)
        procs += [victim, survivor]
        with Client(scheduler_file=str(sched_file), timeout="30s") as client:
            client.wait_for_workers(2, timeout=60)
            address = client.scheduler.address
            assert address.startswith("tcp://127.0.0.1:")
            out = tmp_path / "out"
            cmd = [sys.executable, "-m", "lss_cli.main", "campaign", "run", str(spec), "--out", str(out)]
            cmd += ["--scheduler", address, "--keep-histories", "--database", str(campaign_db)]
            run = subprocess.Popen(
                cmd, cwd=tmp_path, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
            )
            procs.append(run)
            victim_addr = next(a for a, w in client.scheduler_info()["workers"].items() if w["name"] == "victim")
            lost: list = []
            deadline = time.monotonic() + 120
            while time.monotonic() < deadline and run.poll() is None:
                done = len(list(out.glob("cases/*/result.json")))
                lost = client.processing().get(victim_addr, [])
                if done >= 2 and lost:
                    victim.send_signal(signal.SIGKILL)
                    break
                time.sleep(0.02)
            assert lost, "the victim never held a task while the campaign ran"
            stdout, stderr = run.communicate(timeout=300)
        assert run.returncode == 0, stderr
        assert "9/9 cases done (0 failed)" in stdout
        rows = pq.read_table(out / "results.parquet").to_pylist()
        assert len(rows) == 9 and len({r["id"] for r in rows}) == 9
        assert all(r["status"] == "ok" for r in rows)
        by_id = {r["id"]: r for r in rows}
        held = {k.removeprefix("case-") for k in lost}
        assert held <= by_id.keys()
        # The tasks the victim held when it died ran again on the survivor (one of them may have
        # finished on the victim in the instant between looking and killing).
        assert any(by_id[c]["worker"].endswith(f":{survivor.pid}") for c in held)
        pids = {r["worker"].rsplit(":", 1)[1] for r in rows}
        assert pids <= {str(victim.pid), str(survivor.pid)}
        for case_id in by_id:
            plan = out / "cases" / case_id / "plan.yaml"
            mine = tmp_path / f"{case_id}.npz"
            assert main(["simulate", "--plan", str(plan), "--out", str(mine), "--database", str(campaign_db)]) == 0
            a, b = np.load(out / "cases" / case_id / "result.npz"), np.load(mine)
            assert [k for k in ARRAYS if a[k].tobytes() != b[k].tobytes()] == []
        serial = tmp_path / "serial"
        assert (
            main(["campaign", "run", str(spec), "--out", str(serial), "--serial", "--database", str(campaign_db)]) == 0
        )
        assert same_rows(table(serial), table(out))
    finally:
        for proc in reversed(procs):
            _stop(proc)
        log.close()
    capsys.readouterr()
